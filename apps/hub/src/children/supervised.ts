import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';

// Child processes that `npm start` runs beside the hub (headless workers, the UAM services). Each is
// its own process, so its crash cannot take the hub down; one that exits is started again after a
// pause until stop() is called. A child also ends when the hub dies (exit-with-parent.mjs). Given
// `renewAfterMs`, a child is started again before the token it was launched with expires.

const EXIT_WITH_PARENT = fileURLToPath(new URL('./exit-with-parent.mjs', import.meta.url));

export interface SupervisedOptions {
  /** Shown in log lines, e.g. 'embedded worker 1'. */
  name: string;
  /** Arguments to node (this process's executable). */
  args: string[];
  /**
   * Extra environment for each launch (on top of this process's), asked again before every restart:
   * the hub gives its children a freshly minted token (CAM_TOKEN) this way.
   */
  env?: () => Promise<Record<string, string>>;
  /** Pause before an exited child is started again, ms (default 1000). */
  restartMs?: number;
  /**
   * A child that has run this long is stopped (SIGTERM) and started again with a fresh env(): how the
   * hub keeps a child's token from expiring while it runs (see renewBefore). Default: never.
   */
  renewAfterMs?: number;
  log?: (message: string) => void;
}

/** Node's timers hold at most 2^31 - 1 ms (24.8 days); longer waits are chained in steps of a day. */
const TIMER_STEP_MS = 24 * 3600 * 1000;

/**
 * When to renew a child whose token is valid for `lifetimeMs`: a tenth of its life before it expires,
 * at most a day before (a 30-day token: after 29 days).
 */
export function renewBefore(lifetimeMs: number): number {
  return lifetimeMs - Math.min(TIMER_STEP_MS, lifetimeMs / 10);
}

export interface Supervised {
  /** The current process (a new one after each restart); undefined while its first launch is being prepared. */
  readonly process: ChildProcess | undefined;
  stop(): Promise<void>;
}

export function supervise(options: SupervisedOptions): Supervised {
  const log = options.log ?? ((m: string) => console.log(m));
  let stopping = false;
  let child: ChildProcess | undefined;

  const spawnChild = (extra: Record<string, string>): void => {
    const launched = spawn(process.execPath, ['--import', EXIT_WITH_PARENT, ...options.args], {
      stdio: ['ignore', 'inherit', 'inherit', 'ipc'],
      env: { ...process.env, ...extra },
    });
    child = launched;
    let renewing = false;
    let renewal: NodeJS.Timeout | undefined;
    if (options.renewAfterMs !== undefined) {
      const due = Date.now() + options.renewAfterMs;
      const wait = (): void => {
        const left = due - Date.now();
        renewal = setTimeout(() => {
          if (due - Date.now() > 0) return wait();
          if (stopping || launched.exitCode !== null || launched.signalCode !== null) return;
          renewing = true;
          log(`${options.name} ran ${Math.round(options.renewAfterMs! / 1000)} s; starting it again with a fresh token`);
          launched.kill('SIGTERM');
          setTimeout(() => launched.exitCode === null && launched.signalCode === null && launched.kill('SIGKILL'), 5_000).unref();
        }, Math.min(Math.max(0, left), TIMER_STEP_MS));
        renewal.unref();
      };
      wait();
    }
    launched.once('exit', (code, signal) => {
      if (renewal) clearTimeout(renewal);
      if (stopping) return;
      if (renewing) {
        launch();
        return;
      }
      log(`${options.name} exited (${signal ?? `code ${code}`}); starting it again`);
      setTimeout(() => {
        if (!stopping) launch();
      }, options.restartMs ?? 1_000).unref();
    });
  };
  const launch = (): void => {
    if (!options.env) {
      spawnChild({});
      return;
    }
    options.env().then(
      (extra) => {
        if (!stopping) spawnChild(extra);
      },
      (error: unknown) => {
        log(`${options.name}: cannot prepare its environment (${(error as Error).message}); trying again`);
        setTimeout(() => {
          if (!stopping) launch();
        }, options.restartMs ?? 1_000).unref();
      },
    );
  };
  launch();

  return {
    get process() {
      return child;
    },
    stop() {
      stopping = true;
      const current = child;
      return new Promise<void>((resolve) => {
        if (!current || current.exitCode !== null || current.signalCode !== null) return resolve();
        const force = setTimeout(() => current.kill('SIGKILL'), 3_000);
        current.once('exit', () => {
          clearTimeout(force);
          resolve();
        });
        current.kill('SIGTERM');
      });
    },
  };
}
