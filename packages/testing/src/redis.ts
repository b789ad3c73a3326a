import { spawn, type ChildProcess } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

// A real redis-server for a test: its own free loopback port and its own temporary directory, so
// tests never share a server or touch a system one. `kill` + `start` restart it on the same port
// and directory (with `appendonly` the data survives, as in a deployment).

export interface RedisOptions {
  /** Keep an append-only file in the server's directory (default false: memory only). */
  appendonly?: boolean;
  /** How long to wait for the server to accept connections, ms (default 10,000). */
  startTimeoutMs?: number;
}

export interface TestRedis {
  /** `redis://127.0.0.1:PORT`. */
  readonly url: string;
  readonly port: number;
  /** The server's working directory (its append-only files live here). */
  readonly dir: string;
  /** Whether the server process is running. */
  readonly running: boolean;
  /** Starts the server again after `kill` (same port, same directory). */
  start(): Promise<void>;
  /** Kills the server (SIGKILL by default: nothing is flushed) and waits for it to exit. */
  kill(signal?: NodeJS.Signals): Promise<void>;
  /** Kills the server and removes its directory. */
  stop(): Promise<void>;
}

export function freePort(): Promise<number> {
  return new Promise((resolve, reject) => {
    const server = createServer();
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => {
      const address = server.address();
      const port = typeof address === 'object' && address ? address.port : 0;
      server.close(() => (port > 0 ? resolve(port) : reject(new Error('no free port'))));
    });
  });
}

export async function startRedis(options: RedisOptions = {}): Promise<TestRedis> {
  const dir = mkdtempSync(join(tmpdir(), 'cam-redis-'));
  const port = await freePort();
  const timeoutMs = options.startTimeoutMs ?? 10_000;
  let child: ChildProcess | undefined;

  const launch = () =>
    new Promise<void>((resolve, reject) => {
      const args = [
        '--port', String(port),
        '--bind', '127.0.0.1',
        '--dir', dir,
        '--save', '',
        '--appendonly', options.appendonly ? 'yes' : 'no',
        '--appendfsync', 'everysec',
        '--daemonize', 'no',
        '--loglevel', 'notice',
        '--logfile', '',
      ];
      const proc = spawn('redis-server', args, { stdio: ['ignore', 'pipe', 'pipe'] });
      child = proc;
      let output = '';
      const timer = setTimeout(() => fail(new Error(`redis-server did not accept connections within ${timeoutMs} ms: ${output.trim()}`)), timeoutMs);
      const fail = (error: Error) => {
        clearTimeout(timer);
        proc.kill('SIGKILL');
        reject(error);
      };
      const onData = (chunk: Buffer) => {
        output += chunk.toString();
        if (output.includes('Ready to accept connections')) {
          clearTimeout(timer);
          proc.stdout?.off('data', onData);
          resolve();
        }
      };
      proc.stdout?.on('data', onData);
      proc.stderr?.on('data', (chunk: Buffer) => (output += chunk.toString()));
      proc.once('error', (error) => fail(new Error(`cannot start redis-server (is it installed? scripts/ensure-deps.sh installs it): ${error.message}`)));
      proc.once('exit', (code) => {
        if (child === proc) child = undefined;
        clearTimeout(timer);
        reject(new Error(`redis-server exited with code ${code}: ${output.trim()}`));
      });
    });

  const kill = async (signal: NodeJS.Signals = 'SIGKILL') => {
    const proc = child;
    if (!proc) return;
    const exited = new Promise<void>((resolve) => proc.once('exit', () => resolve()));
    proc.kill(signal);
    await exited;
  };

  await launch();
  return {
    url: `redis://127.0.0.1:${port}`,
    port,
    dir,
    get running() {
      return child !== undefined;
    },
    start: () => (child ? Promise.resolve() : launch()),
    kill,
    stop: async () => {
      await kill();
      rmSync(dir, { recursive: true, force: true });
    },
  };
}
