import type { ChildProcess } from 'node:child_process';
import { TOKEN_ENV } from '@cam/services/auth';
import { workerProcessArgs } from '@cam/services/processes';
import { renewBefore, supervise, type Supervised } from './supervised';

// The embedded workers of `npm start`: headless workers run as supervised child processes of the hub.
// A crashed worker is started again after a pause; its agents have meanwhile gone to another worker
// or are held by the hub. How to run a worker is @cam/services's to say (its ./processes export).

export interface EmbeddedWorkersOptions {
  /** The hub's base URL, e.g. http://127.0.0.1:8080. */
  hubUrl: string;
  /** How many worker processes (default 1). */
  count?: number;
  /** Agents each will adopt (default: the worker's own default). */
  capacity?: number;
  /** Pause before a crashed worker is started again, ms (default 1000). */
  restartMs?: number;
  /** A token for each launch of the worker with this ownerId, given to it as CAM_TOKEN. */
  token?: (ownerId: string) => Promise<string>;
  /**
   * How long each token is valid, ms. A worker reads its token once, and presents it at every
   * reconnect, so it is started again (renewBefore: a day before expiry for long tokens) with a fresh
   * one; its agents wait for it as for any worker that restarts. Default: no renewal.
   */
  tokenLifetimeMs?: number;
  log?: (message: string) => void;
}

export interface EmbeddedWorkers {
  readonly processes: readonly ChildProcess[];
  stop(): Promise<void>;
}

/** Reads CAM_WORKERS: a count of embedded workers, 0 for none. */
export function workerCountFromEnv(raw: string | undefined, fallback = 1): number {
  if (raw === undefined || raw === '') return fallback;
  const n = Number(raw);
  if (!Number.isInteger(n) || n < 0 || n > 64) throw new RangeError(`CAM_WORKERS must be an integer from 0 to 64, got '${raw}'`);
  return n;
}

export function startEmbeddedWorkers(options: EmbeddedWorkersOptions): EmbeddedWorkers {
  const children: Supervised[] = [];
  for (let i = 0; i < (options.count ?? 1); i++) {
    const id = `worker-embedded-${i + 1}-${process.pid}`;
    const token = options.token;
    const args = workerProcessArgs({
      hubUrl: options.hubUrl,
      id,
      ...(options.capacity !== undefined ? { capacity: options.capacity } : {}),
    });
    children.push(
      supervise({
        name: `embedded worker ${i + 1}`,
        args,
        ...(token ? { env: async () => ({ [TOKEN_ENV]: await token(id) }) } : {}),
        ...(options.restartMs !== undefined ? { restartMs: options.restartMs } : {}),
        ...(token && options.tokenLifetimeMs !== undefined ? { renewAfterMs: renewBefore(options.tokenLifetimeMs) } : {}),
        ...(options.log ? { log: options.log } : {}),
      }),
    );
  }
  return {
    get processes() {
      return children.flatMap((c) => (c.process ? [c.process] : []));
    },
    async stop() {
      await Promise.all(children.map((c) => c.stop()));
    },
  };
}
