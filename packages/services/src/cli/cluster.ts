import { spawn, type ChildProcess } from 'node:child_process';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { homedir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { hubKey } from '../auth/key-file';
import { CliError, defineCommand, number, untilSignal } from './command';

// `cam cluster --hubs N`: Redis, N hub processes and one HAProxy front on one address, until Ctrl-C.
// deploy/README.md explains the parts; deploy/redis.conf and deploy/haproxy.cfg.in are used as they are.

const ROOT = fileURLToPath(new URL('../../../../', import.meta.url));
const DEPLOY = path.join(ROOT, 'deploy');
const HUB_MAIN = path.join(ROOT, 'apps', 'hub', 'src', 'main.ts');
const START_TIMEOUT_MS = 60_000;

function freePort(host: string): Promise<number> {
  return new Promise((resolve, reject) => {
    const server = createServer();
    server.once('error', reject);
    server.listen(0, host, () => {
      const address = server.address();
      const port = typeof address === 'object' && address ? address.port : 0;
      server.close(() => (port > 0 ? resolve(port) : reject(new Error('no free port'))));
    });
  });
}

function defaultState(env: NodeJS.ProcessEnv): string {
  const state = env.XDG_STATE_HOME && path.isAbsolute(env.XDG_STATE_HOME) ? env.XDG_STATE_HOME : path.join(homedir(), '.local', 'state');
  return path.join(state, 'cam-sim', 'cluster');
}

interface Child {
  name: string;
  proc: ChildProcess;
  exited: Promise<number | null>;
  output: () => string;
}

/** Starts a child, echoing its output prefixed with its name; resolves once `ready` matches its output. */
function launch(name: string, command: string, args: string[], env: NodeJS.ProcessEnv, ready: RegExp, quiet: boolean): Promise<Child> {
  const proc = spawn(command, args, { cwd: ROOT, env, stdio: ['ignore', 'pipe', 'pipe'] });
  let output = '';
  const exited = new Promise<number | null>((resolve) => proc.once('exit', (code, signal) => resolve(code ?? (signal ? 128 : null))));
  const child: Child = { name, proc, exited, output: () => output };
  return new Promise((resolve, reject) => {
    let started = false;
    const onData = (chunk: Buffer) => {
      const text = chunk.toString();
      // Keep only the tail: a chatty child must not grow this process's memory.
      output = (output + text).slice(-20_000);
      if (!quiet) for (const line of text.split('\n')) if (line.trim() !== '') process.stderr.write(`[${name}] ${line}\n`);
      if (!started && ready.test(output)) {
        started = true;
        clearTimeout(timer);
        resolve(child);
      }
    };
    const timer = setTimeout(() => {
      proc.kill('SIGKILL');
      reject(new Error(`${name} did not start within ${START_TIMEOUT_MS / 1000} s:\n${output.trim()}`));
    }, START_TIMEOUT_MS);
    proc.stdout!.on('data', onData);
    proc.stderr!.on('data', onData);
    proc.once('error', (e) => {
      clearTimeout(timer);
      reject(new Error(`cannot start ${name} (${command}): ${e.message}${(e as NodeJS.ErrnoException).code === 'ENOENT' ? ' (scripts/ensure-deps.sh installs redis-server and haproxy)' : ''}`));
    });
    void exited.then((code) => {
      if (started) return;
      clearTimeout(timer);
      reject(new Error(`${name} exited with code ${code} while starting:\n${output.trim()}`));
    });
  });
}

/** SIGTERM, then SIGKILL after `ms`; resolves when it exited. */
async function stop(child: Child, ms = 8000): Promise<void> {
  if (child.proc.exitCode !== null || child.proc.signalCode !== null) return;
  child.proc.kill('SIGTERM');
  const timer = setTimeout(() => child.proc.kill('SIGKILL'), ms);
  await child.exited;
  clearTimeout(timer);
}

/** deploy/haproxy.cfg.in with the front's address and one server line per hub (cookie value = its name). */
export function renderFront(template: string, bind: string, hubs: readonly { name: string; port: number }[]): string {
  const servers = hubs.map((h) => `    server ${h.name} 127.0.0.1:${h.port} check cookie ${h.name}`).join('\n');
  return template.replace('{{BIND}}', bind).replace('{{SERVERS}}', servers);
}

export const cluster = defineCommand({
  name: 'cluster',
  summary: 'run Redis, N hub processes and one front (HAProxy) on one address, until Ctrl-C',
  details: `The front listens on --host:--port (default 127.0.0.1:8080); the hubs and Redis on free loopback
ports. Each hub gets CAM_REDIS_URL; the first runs the embedded worker and services, the others
none. Other CAM_* variables (CAM_AUTH_SECRET, CAM_ANON_ROLES, ...) pass to every hub. Needs
redis-server and haproxy (scripts/ensure-deps.sh). Prints "cam cluster: ready on <url>" on stderr
once the front answers /healthz. deploy/README.md explains the parts and the sticky routing.
`,
  options: {
    hubs: { type: 'string', value: 'N', help: 'hub processes, 1-32 (default 3)' },
    port: { type: 'string', value: 'PORT', help: 'the front port, 0 for a free one (default PORT or 8080)' },
    host: { type: 'string', value: 'ADDR', help: 'the front address (default 127.0.0.1)' },
    state: { type: 'string', value: 'DIR', help: "Redis's data and the rendered front config (default $XDG_STATE_HOME/cam-sim/cluster)" },
    'redis-url': { type: 'string', value: 'URL', help: 'use this Redis instead of starting one' },
    quiet: { type: 'boolean', help: "do not echo the children's output" },
  },
  async run(o) {
    const count = number('hubs', o.hubs, { min: 1, max: 32, integer: true }, 3);
    const port = number('port', o.port, { min: 0, max: 65535, integer: true }, process.env.PORT ? Number(process.env.PORT) : 8080);
    const host = o.host ?? '127.0.0.1';
    const state = path.resolve(o.state ?? defaultState(process.env));
    if (o['redis-url'] !== undefined && !/^rediss?:\/\//.test(o['redis-url'])) throw new CliError(`--redis-url must start with redis:// or rediss://, got '${o['redis-url']}'`);
    mkdirSync(path.join(state, 'redis'), { recursive: true });
    // The hub key exists before the hubs start, so they all read one key (the file is race-safe anyway).
    hubKey(process.env);

    const children: Child[] = [];
    let stopping = false;
    const stopAll = async () => {
      stopping = true;
      // The front first (no new requests), then the hubs, then Redis (it writes its AOF on SIGTERM).
      const front = children.filter((c) => c.name === 'front');
      const hubs = children.filter((c) => c.name.startsWith('hub'));
      const redis = children.filter((c) => c.name === 'redis');
      for (const group of [front, hubs, redis]) await Promise.all(group.map((c) => stop(c)));
    };
    try {
      let redisUrl = o['redis-url'];
      if (!redisUrl) {
        const redisPort = await freePort('127.0.0.1');
        children.push(
          await launch('redis', 'redis-server', [path.join(DEPLOY, 'redis.conf'), '--port', String(redisPort), '--dir', path.join(state, 'redis')], process.env, /Ready to accept connections/, o.quiet),
        );
        redisUrl = `redis://127.0.0.1:${redisPort}`;
      }
      const frontPort = port === 0 ? await freePort(host) : port;
      const shownHost = host === '0.0.0.0' || host === '::' ? 'localhost' : host.includes(':') ? `[${host}]` : host;
      const frontUrl = `http://${shownHost}:${frontPort}`;
      const origins = process.env.CAM_ALLOWED_ORIGINS || [`http://localhost:${frontPort}`, `http://127.0.0.1:${frontPort}`, `http://[::1]:${frontPort}`, ...(shownHost === 'localhost' || shownHost === '127.0.0.1' ? [] : [frontUrl])].join(',');
      const hubs: { name: string; port: number }[] = [];
      for (let i = 1; i <= count; i++) hubs.push({ name: `hub${i}`, port: await freePort('127.0.0.1') });
      const started = await Promise.all(
        hubs.map((h, i) => {
          const env: NodeJS.ProcessEnv = {
            ...process.env,
            PORT: String(h.port),
            HOST: '127.0.0.1',
            CAM_REDIS_URL: redisUrl,
            CAM_ALLOWED_ORIGINS: origins,
            // One copy of the embedded worker and services, on the first hub: with N hubs, N copies
            // of a service would all act on the shared world.
            ...(i === 0 ? { CAM_SERVICES: process.env.CAM_SERVICES ?? '1' } : { CAM_WORKERS: '0', CAM_SERVICES: '0' }),
          };
          // The young generation as `npm start` sizes it (scripts/start.sh says why).
          return launch(h.name, process.execPath, ['--max-semi-space-size=64', '--import', 'tsx', HUB_MAIN], env, /CAM hub listening on/, o.quiet);
        }),
      );
      children.push(...started);
      const config = path.join(state, 'haproxy.cfg');
      const bind = `${host.includes(':') ? `[${host}]` : host}:${frontPort}`;
      writeFileSync(config, renderFront(readFileSync(path.join(DEPLOY, 'haproxy.cfg.in'), 'utf8'), bind, hubs));
      const front = spawn('haproxy', ['-db', '-f', config], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
      children.push(await asChild('front', front, o.quiet));
      await waitHealthy(`${frontUrl}/healthz`, children);
      process.stderr.write(
        `cam cluster: ready on ${frontUrl} (${count} hub${count === 1 ? '' : 's'} on ports ${hubs.map((h) => h.port).join(', ')}; Redis ${redisUrl}; state ${state})\n`,
      );
      // Any child that ends on its own: report it; the front or Redis ending ends the cluster.
      const fatal = new Promise<string>((resolve) => {
        for (const c of children) {
          void c.exited.then((code) => {
            if (stopping) return;
            process.stderr.write(`cam cluster: ${c.name} exited with code ${code}${c.name.startsWith('hub') ? '; the front routes around it' : ''}\n`);
            if (!c.name.startsWith('hub')) resolve(c.name);
          });
        }
      });
      const ended = await Promise.race([untilSignal().then(() => undefined), fatal]);
      await stopAll();
      return ended === undefined ? 0 : 1;
    } catch (error) {
      await stopAll();
      throw error;
    }
  },
});

function asChild(name: string, proc: ChildProcess, quiet: boolean): Promise<Child> {
  let output = '';
  const exited = new Promise<number | null>((resolve) => proc.once('exit', (code, signal) => resolve(code ?? (signal ? 128 : null))));
  const onData = (chunk: Buffer) => {
    const text = chunk.toString();
    output = (output + text).slice(-20_000);
    if (!quiet) for (const line of text.split('\n')) if (line.trim() !== '') process.stderr.write(`[${name}] ${line}\n`);
  };
  proc.stdout!.on('data', onData);
  proc.stderr!.on('data', onData);
  return new Promise((resolve, reject) => {
    proc.once('error', (e) => reject(new Error(`cannot start haproxy: ${e.message} (scripts/ensure-deps.sh installs it)`)));
    proc.once('spawn', () => resolve({ name, proc, exited, output: () => output }));
  });
}

/** Polls the front's /healthz until it answers 200; fails when a child exits meanwhile or after START_TIMEOUT_MS. */
async function waitHealthy(url: string, children: Child[]): Promise<void> {
  const deadline = Date.now() + START_TIMEOUT_MS;
  for (;;) {
    const dead = children.find((c) => c.proc.exitCode !== null || c.proc.signalCode !== null);
    if (dead) throw new Error(`${dead.name} exited while the cluster was starting:\n${dead.output().trim()}`);
    try {
      const res = await fetch(url, { signal: AbortSignal.timeout(2000) });
      if (res.status === 200) return;
    } catch {
      // not listening yet
    }
    if (Date.now() > deadline) throw new Error(`the front did not answer ${url} with 200 within ${START_TIMEOUT_MS / 1000} s`);
    await new Promise((r) => setTimeout(r, 100));
  }
}
