// The hub (apps/hub/src/main.ts) in a child process on a free loopback port, with its memory read
// from /proc, so a benchmark's clients never share the hub's event loop and its RSS is the hub's own.
import { readFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { fileURLToPath } from 'node:url';
import { spawnReady, type ReadyChild } from './child';

const ROOT = fileURLToPath(new URL('../..', import.meta.url));

export async function freePort(): Promise<number> {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const port = (s.address() as { port: number }).port;
      s.close(() => resolve(port));
    });
  });
}

export interface HubProcess {
  url: string;
  pid: number;
  /** Resident set size now, in MB (NaN where /proc is missing or the process is gone). */
  rssMb(): number;
  /** Whether the process is still running (a crash shows here). */
  alive(): boolean;
  stop(): Promise<void>;
  ready: ReadyChild;
}

export function rssMbOf(pid: number): number {
  try {
    const m = /VmRSS:\s+(\d+) kB/.exec(readFileSync(`/proc/${pid}/status`, 'utf8'));
    return m ? Number(m[1]) / 1024 : Number.NaN;
  } catch {
    return Number.NaN;
  }
}

/**
 * Starts the hub on loopback; `env` adds to (or overrides) the environment. Workers off unless asked.
 * BENCH_HUB_PROFILE=DIR writes a V8 CPU profile of each hub process into DIR when it stops.
 */
export async function startHubProcess(env: NodeJS.ProcessEnv = {}): Promise<HubProcess> {
  const port = await freePort();
  const profile = process.env.BENCH_HUB_PROFILE ? ['--cpu-prof', `--cpu-prof-dir=${process.env.BENCH_HUB_PROFILE}`] : [];
  // The young generation as `npm start` sizes it (scripts/start.sh says why).
  const ready = await spawnReady(process.execPath, [...profile, '--max-semi-space-size=64', '--import', 'tsx', 'apps/hub/src/main.ts'], {
    cwd: ROOT,
    env: { ...process.env, HOST: '127.0.0.1', PORT: String(port), CAM_WORKERS: '0', CAM_SERVICES: '0', ...env },
    ready: /CAM hub listening on (\S+)/,
    timeoutMs: 30_000,
    name: 'the hub',
  });
  const pid = ready.child.pid!;
  return {
    url: ready.value,
    pid,
    ready,
    rssMb: () => rssMbOf(pid),
    alive: () => ready.child.exitCode === null && ready.child.signalCode === null,
    stop: () => ready.stop(),
  };
}
