import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { CLI_MAIN } from '@cam/services/processes';

// The `cam` bin as a separate process from the repo root, the way users start it, with its stderr
// kept for waits on its progress lines.

const ROOT = fileURLToPath(new URL('../../../../', import.meta.url));

export interface CamProcess {
  child: ChildProcess;
  stderr: () => string;
  exited: Promise<number | null>;
}

export function cam(args: string[]): CamProcess {
  const child = spawn(process.execPath, [CLI_MAIN, ...args], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  child.stderr!.on('data', (d: Buffer) => (err += d.toString()));
  child.stdout!.resume();
  const exited = new Promise<number | null>((resolve) => child.once('exit', (code) => resolve(code)));
  return { child, stderr: () => err, exited };
}

/** Resolves once the process's stderr matches `pattern`; fails with its stderr after `timeoutMs`. */
export function waitForOutput(stderr: () => string, pattern: RegExp, child: ChildProcess, timeoutMs: number): Promise<void> {
  return new Promise((resolve, reject) => {
    const onData = () => {
      if (!pattern.test(stderr())) return;
      clearTimeout(timer);
      child.stderr!.off('data', onData);
      resolve();
    };
    const timer = setTimeout(() => {
      child.stderr!.off('data', onData);
      reject(new Error(`no ${pattern} within ${timeoutMs} ms; stderr:\n${stderr()}`));
    }, timeoutMs);
    child.stderr!.on('data', onData);
    onData();
  });
}
