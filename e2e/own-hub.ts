import { spawn, type ChildProcess } from 'node:child_process';
import { createServer } from 'node:net';
import { fileURLToPath } from 'node:url';

// A hub of a spec's own, as `npm start` runs it (embedded services and workers as the spec asks),
// on a free port: for the specs that need the embedded convoy and SAR services, which the shared
// hub of global-setup.ts leaves off.

const ROOT = fileURLToPath(new URL('..', import.meta.url));

export interface Proc {
  name: string;
  child: ChildProcess;
  output: string[];
  exited: Promise<number | string | null>;
}

export function startProcess(name: string, args: string[], env: NodeJS.ProcessEnv = {}): Proc {
  const child = spawn(process.execPath, args, { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
  const output: string[] = [];
  const keep = (d: Buffer) => {
    for (const line of d.toString().split('\n')) if (line.trim()) output.push(line);
    if (output.length > 400) output.splice(0, output.length - 400);
  };
  child.stdout?.on('data', keep);
  child.stderr?.on('data', keep);
  const exited = new Promise<number | string | null>((resolve) => child.once('exit', (code, signal) => resolve(code ?? signal)));
  return { name, child, output, exited };
}

/** Resolves when a line of the process matches; fails with its output when it exits first or after `ms`. */
export async function waitForLine(p: Proc, pattern: RegExp, ms: number): Promise<void> {
  const deadline = Date.now() + ms;
  while (!p.output.some((l) => pattern.test(l))) {
    if (p.child.exitCode !== null) throw new Error(`${p.name} exited (${p.child.exitCode}) before ${pattern}:\n${p.output.slice(-20).join('\n')}`);
    if (Date.now() > deadline) throw new Error(`${p.name}: no line matching ${pattern} within ${ms} ms:\n${p.output.slice(-20).join('\n')}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

export async function stopProcess(p: Proc | undefined): Promise<void> {
  if (!p || p.child.exitCode !== null || p.child.signalCode !== null) return;
  p.child.kill('SIGTERM');
  const timer = setTimeout(() => p.child.kill('SIGKILL'), 5_000);
  await p.exited;
  clearTimeout(timer);
}

export function freePort(): Promise<number> {
  return new Promise((resolve, reject) => {
    const server = createServer();
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => {
      const address = server.address();
      const port = typeof address === 'object' && address ? address.port : 0;
      server.close(() => resolve(port));
    });
  });
}

/** Starts `apps/hub/src/main.ts` with the embedded services (and `workers` workers); resolves once they are ready. */
export async function startOwnHub(options: { workers: number; services: boolean; env?: NodeJS.ProcessEnv }): Promise<{ url: string; hub: Proc }> {
  const port = await freePort();
  const hub = startProcess('hub', ['--import', 'tsx', 'apps/hub/src/main.ts'], {
    PORT: String(port),
    HOST: '127.0.0.1',
    CAM_WORKERS: String(options.workers),
    CAM_SERVICES: options.services ? '1' : '0',
    ...options.env,
  });
  await waitForLine(hub, /CAM hub listening/, 30_000);
  const ready: Promise<void>[] = [];
  if (options.services) ready.push(waitForLine(hub, /cam services: ready on/, 60_000));
  if (options.workers > 0) ready.push(waitForLine(hub, /cam worker: .* ready on/, 60_000));
  await Promise.all(ready);
  return { url: `http://127.0.0.1:${port}`, hub };
}
