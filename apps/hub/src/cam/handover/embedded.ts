import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';

// The embedded workers of `npm start`: headless workers run as child processes of the hub (a worker's
// crash cannot take the hub down, and each gets its own event loop). One crashed worker is started
// again after a pause; its agents have meanwhile gone to another worker or are held by the hub.

const WORKER_ENTRY = fileURLToPath(new URL('../../../../../packages/services/src/worker/main.ts', import.meta.url));

export interface EmbeddedWorkersOptions {
  /** The hub's base URL, e.g. http://127.0.0.1:8080. */
  hubUrl: string;
  /** How many worker processes (default 1). */
  count?: number;
  /** Agents each will adopt (default: the worker's own default). */
  capacity?: number;
  /** Pause before a crashed worker is started again, ms (default 1000). */
  restartMs?: number;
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
  const count = options.count ?? 1;
  const log = options.log ?? ((m: string) => console.log(m));
  const processes: ChildProcess[] = [];
  let stopping = false;

  const launch = (index: number): void => {
    const args = ['--import', 'tsx', WORKER_ENTRY, '--hub', options.hubUrl, '--id', `worker-embedded-${index + 1}-${process.pid}`];
    if (options.capacity !== undefined) args.push('--capacity', String(options.capacity));
    const child = spawn(process.execPath, args, { stdio: ['ignore', 'inherit', 'inherit'], env: process.env });
    processes[index] = child;
    child.once('exit', (code, signal) => {
      if (stopping) return;
      log(`embedded worker ${index + 1} exited (${signal ?? `code ${code}`}); starting it again`);
      setTimeout(() => {
        if (!stopping) launch(index);
      }, options.restartMs ?? 1_000).unref();
    });
  };
  for (let i = 0; i < count; i++) launch(i);

  return {
    processes,
    async stop() {
      stopping = true;
      await Promise.all(
        processes.map(
          (child) =>
            new Promise<void>((resolve) => {
              if (child.exitCode !== null || child.signalCode !== null) return resolve();
              const force = setTimeout(() => child.kill('SIGKILL'), 3_000);
              child.once('exit', () => {
                clearTimeout(force);
                resolve();
              });
              child.kill('SIGTERM');
            }),
        ),
      );
    },
  };
}
