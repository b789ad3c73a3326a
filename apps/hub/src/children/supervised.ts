import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';

// Child processes that `npm start` runs beside the hub (headless workers, the UAM services). Each is
// its own process, so its crash cannot take the hub down; one that exits is started again after a
// pause until stop() is called. A child also ends when the hub dies (exit-with-parent.mjs).

const EXIT_WITH_PARENT = fileURLToPath(new URL('./exit-with-parent.mjs', import.meta.url));

export interface SupervisedOptions {
  /** Shown in log lines, e.g. 'embedded worker 1'. */
  name: string;
  /** Arguments to node (this process's executable). */
  args: string[];
  /** Pause before an exited child is started again, ms (default 1000). */
  restartMs?: number;
  log?: (message: string) => void;
}

export interface Supervised {
  /** The current process (a new one after each restart). */
  readonly process: ChildProcess;
  stop(): Promise<void>;
}

export function supervise(options: SupervisedOptions): Supervised {
  const log = options.log ?? ((m: string) => console.log(m));
  let stopping = false;
  let child: ChildProcess;

  const launch = (): void => {
    child = spawn(process.execPath, ['--import', EXIT_WITH_PARENT, ...options.args], {
      stdio: ['ignore', 'inherit', 'inherit', 'ipc'],
      env: process.env,
    });
    child.once('exit', (code, signal) => {
      if (stopping) return;
      log(`${options.name} exited (${signal ?? `code ${code}`}); starting it again`);
      setTimeout(() => {
        if (!stopping) launch();
      }, options.restartMs ?? 1_000).unref();
    });
  };
  launch();

  return {
    get process() {
      return child;
    },
    stop() {
      stopping = true;
      return new Promise<void>((resolve) => {
        if (child.exitCode !== null || child.signalCode !== null) return resolve();
        const force = setTimeout(() => child.kill('SIGKILL'), 3_000);
        child.once('exit', () => {
          clearTimeout(force);
          resolve();
        });
        child.kill('SIGTERM');
      });
    },
  };
}
