// Real hub processes for the fault tests: the hub bin (as `npm start` and `cam cluster` run it) on a
// shared Redis, and the cluster recipe's HAProxy front (deploy/haproxy.cfg.in) before them, plus the
// check every fault test makes of the world: each agent once, owned by its owner or by a worker,
// epochs that only grow, and no agent flown by two owners.
import { spawn, type ChildProcess } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { expect } from 'vitest';
import type { LiveHost } from '@cam/services';
import type { WorldSnapshot } from '@cam/protocol';
import { until } from '@cam/testing';

const ROOT = fileURLToPath(new URL('../../../../../', import.meta.url));
const MAIN = fileURLToPath(new URL('../../../src/main.ts', import.meta.url));
/** Every hub of a test shares this key: an owner token from one hub is proven on the other. */
const SECRET = 'hub-faults-test-secret-0123456789abcdef';

export class HubProcess {
  child: ChildProcess | undefined;
  exited: Promise<unknown> = Promise.resolve();
  private out = '';

  constructor(
    readonly name: string,
    readonly port: number,
    private readonly redisUrl: string,
    private readonly workers: number,
  ) {}

  get url(): string {
    return `http://127.0.0.1:${this.port}`;
  }

  get running(): boolean {
    return this.child !== undefined && this.child.exitCode === null && this.child.signalCode === null;
  }

  output(): string {
    return this.out;
  }

  /** Starts the bin and waits (long: a loaded machine takes its time to load the TypeScript) until /healthz is 200. */
  async start(): Promise<void> {
    const env = {
      ...process.env,
      PORT: String(this.port),
      HOST: '127.0.0.1',
      CAM_REDIS_URL: this.redisUrl,
      CAM_WORKERS: String(this.workers),
      CAM_SERVICES: '0',
      CAM_HANDOVER_GRACE_MS: '500',
      CAM_ANON_ROLES: 'pilot,operator,service',
      CAM_AUTH_SECRET: SECRET,
    };
    const child = spawn(process.execPath, ['--import', 'tsx', MAIN], { cwd: ROOT, env, stdio: ['ignore', 'pipe', 'pipe'] });
    this.child = child;
    // Keep the tail only: the output is for failure messages.
    const keep = (d: Buffer) => (this.out = (this.out + d.toString()).slice(-8000));
    child.stdout!.on('data', keep);
    child.stderr!.on('data', keep);
    this.exited = new Promise((resolve) => child.once('exit', resolve));
    await until(() => healthy(this.url), 90_000, `${this.name} to be healthy: ${this.out}`, { everyMs: 100 });
  }

  /** SIGKILL: no goodbye to Redis, no disconnect handling; its sessions stay until another process reaps them. */
  async kill(): Promise<void> {
    if (!this.running) return;
    this.child!.kill('SIGKILL');
    await this.exited;
  }

  async metric(name: string): Promise<number> {
    const text = await (await fetch(`${this.url}/metrics`)).text();
    const line = text.split('\n').find((l) => l.startsWith(`${name} `));
    return line ? Number(line.split(' ').pop()) : 0;
  }
}

export async function healthy(url: string): Promise<boolean> {
  try {
    return (await fetch(`${url}/healthz`, { signal: AbortSignal.timeout(2000) })).status === 200;
  } catch {
    return false;
  }
}

/** The cluster recipe's HAProxy front (sticky by cookie and by connection token) before the given hubs. */
export class Front {
  private constructor(
    readonly port: number,
    private readonly child: ChildProcess,
    private readonly dir: string,
    private readonly exited: Promise<unknown>,
  ) {}

  static async start(port: number, hubs: readonly HubProcess[]): Promise<Front> {
    const dir = mkdtempSync(path.join(tmpdir(), 'cam-front-'));
    const servers = hubs.map((h) => `    server ${h.name} 127.0.0.1:${h.port} check cookie ${h.name}`).join('\n');
    const config = readFileSync(path.join(ROOT, 'deploy', 'haproxy.cfg.in'), 'utf8').replace('{{BIND}}', `127.0.0.1:${port}`).replace('{{SERVERS}}', servers);
    writeFileSync(path.join(dir, 'haproxy.cfg'), config);
    const child = spawn('haproxy', ['-db', '-f', path.join(dir, 'haproxy.cfg')], { stdio: ['ignore', 'ignore', 'pipe'] });
    let err = '';
    child.stderr!.on('data', (d: Buffer) => (err = (err + d.toString()).slice(-4000)));
    const exited = new Promise((resolve) => child.once('exit', resolve));
    const front = new Front(port, child, dir, exited);
    await until(() => healthy(front.url), 30_000, `the front to answer /healthz: ${err}`, { everyMs: 100 });
    return front;
  }

  get url(): string {
    return `http://127.0.0.1:${this.port}`;
  }

  async stop(): Promise<void> {
    if (this.child.exitCode === null && this.child.signalCode === null) {
      this.child.kill('SIGTERM');
      await this.exited;
    }
    rmSync(this.dir, { recursive: true, force: true });
  }
}

/** What an agent was, to compare the next look of the world with. */
export interface Seen {
  ownerId: string;
  epoch: number;
}

/**
 * The world is whole: every expected agent exactly once; owned by its original owner (whose link flies
 * it under the snapshot's epoch) or, for owners that left, by a worker; flown by no second owner;
 * epochs never lower than last seen. Returns what it saw, for the next call.
 */
export function checkWorld(
  snap: WorldSnapshot,
  expected: ReadonlyMap<string, string>,
  owners: readonly LiveHost[],
  gone: ReadonlySet<string>,
  before: ReadonlyMap<string, Seen>,
): Map<string, Seen> {
  const ids = snap.agents.map((a) => a.announcement.id);
  expect(ids.slice().sort()).toEqual([...expected.keys()].sort());
  const seen = new Map<string, Seen>();
  for (const agent of snap.agents) {
    const id = agent.announcement.id;
    const original = expected.get(id)!;
    const flying = owners.filter((o) => o.link.owned().includes(id));
    expect(flying.length, `${id} flown by ${flying.map((o) => o.ownerId).join(', ')}`).toBeLessThanOrEqual(1);
    if (gone.has(original)) {
      expect(agent.announcement.ownerKind, `${id} (its owner ${original} left) owned by a worker`).toBe('worker');
      expect(flying).toEqual([]);
    } else {
      expect(agent.announcement.ownerId, `${id} owned by its owner`).toBe(original);
      expect(flying.map((o) => o.ownerId)).toEqual([original]);
      expect(flying[0]!.link.epochOf(id), `${id}: the owner flies it under the stored epoch`).toBe(agent.epoch);
    }
    const last = before.get(id);
    if (last) expect(agent.epoch, `${id}: epochs only grow`).toBeGreaterThanOrEqual(last.epoch);
    seen.set(id, { ownerId: agent.announcement.ownerId, epoch: agent.epoch });
  }
  return seen;
}

/**
 * Waits (bounded, polling `look`) until checkWorld passes, then returns what it saw. When the bound runs
 * out, checkWorld on the latest look fails with what is wrong (which agent, whose, which epoch).
 */
export async function settleWorld(
  look: () => Promise<WorldSnapshot | undefined>,
  expected: ReadonlyMap<string, string>,
  owners: readonly LiveHost[],
  gone: ReadonlySet<string>,
  before: ReadonlyMap<string, Seen>,
  ms: number,
  what: string,
): Promise<Map<string, Seen>> {
  let last: WorldSnapshot | undefined;
  const ready = await until(
    async () => {
      const snap = await look();
      if (snap) last = snap;
      if (!snap || !owners.every((o) => o.client.status === 'connected')) return false;
      try {
        return checkWorld(snap, expected, owners, gone, before);
      } catch {
        return false;
      }
    },
    ms,
    what,
    { everyMs: 100 },
  ).catch(() => undefined);
  if (ready) return ready;
  if (!last) throw new Error(`no look at the world while waiting for ${what}`);
  for (const o of owners) expect(o.client.status, `${o.ownerId} connected after ${what}`).toBe('connected');
  checkWorld(last, expected, owners, gone, before);
  throw new Error(`timed out after ${ms} ms waiting for ${what}`);
}
