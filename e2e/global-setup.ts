import { spawn, spawnSync, type ChildProcess } from 'node:child_process';
import { createServer } from 'node:net';
import { fileURLToPath } from 'node:url';

// Builds the web app, starts the hub on a free port and waits for /healthz. The hub's URL reaches
// the specs through CAM_E2E_URL; the returned function stops the hub after the run.

const ROOT = fileURLToPath(new URL('..', import.meta.url));

function freePort(): Promise<number> {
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

async function waitHealthy(url: string, hub: ChildProcess, timeoutMs: number): Promise<void> {
  const deadline = Date.now() + timeoutMs;
  let last = '';
  while (Date.now() < deadline) {
    if (hub.exitCode !== null) throw new Error(`the hub exited with code ${hub.exitCode} before it was healthy`);
    try {
      const res = await fetch(`${url}/healthz`);
      if (res.ok) return;
      last = `HTTP ${res.status}`;
    } catch (err) {
      last = (err as Error).message;
    }
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`the hub at ${url} was not healthy within ${timeoutMs} ms (${last})`);
}

export default async function globalSetup(): Promise<() => Promise<void>> {
  if (process.env.CAM_E2E_SKIP_BUILD !== '1') {
    const build = spawnSync('npm', ['run', 'build', '-w', '@cam/web'], { cwd: ROOT, stdio: 'inherit' });
    if (build.status !== 0) throw new Error(`building the web app failed (exit ${build.status})`);
  }
  const port = await freePort();
  const hub = spawn(process.execPath, ['--import', 'tsx', 'apps/hub/src/main.ts'], {
    cwd: ROOT,
    env: { ...process.env, PORT: String(port), HOST: '127.0.0.1' },
    stdio: ['ignore', 'inherit', 'inherit'],
  });
  const url = `http://127.0.0.1:${port}`;
  await waitHealthy(url, hub, 30_000);
  process.env.CAM_E2E_URL = url;
  return async () => {
    if (hub.exitCode !== null) return;
    const exited = new Promise<void>((resolve) => hub.once('exit', () => resolve()));
    hub.kill('SIGTERM');
    const timer = setTimeout(() => hub.kill('SIGKILL'), 5_000);
    await exited;
    clearTimeout(timer);
  };
}
