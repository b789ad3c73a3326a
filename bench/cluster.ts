// One hub process with the memory store next to two hub processes over one Redis, in the same run.
//
//   node --import tsx bench/cluster.ts            (or: npm run bench -- cluster)
//   BENCH_SECONDS=4 BENCH_WARMUP=2 BENCH_ROUNDS=3 BENCH_GRACE_MS=1500 BENCH_AGENTS=1000 BENCH_SUBSCRIBERS=10
//   BENCH_PUBLISHERS=4 to change the shape
//
// 1,000 agents at 10 Hz from 4 publisher connections (PublishStates, one batch per connection per
// tick) and 10 subscribers of every state (AgentStateBatch, JSON). Variant "1 process, memory": all
// of them on one hub. Variant "2 processes, Redis": two hubs with CAM_REDIS_URL on one redis-server,
// connection i on hub i % 2, so half the publishers and half the subscribers are on each and every
// subscriber gets half its states through Redis. Hubs and redis-server run in their own processes,
// sampled through /proc for CPU; Redis's traffic comes from INFO stats (total_net_input_bytes,
// total_net_output_bytes, total_commands_processed) and INFO commandstats, no MONITOR. Bytes per
// state count everything the hubs exchange with Redis in the window (state checks, the coalesced
// state writes, pub/sub) over the states published; pub/sub sends each states message to every hub
// of the channel, its own publisher's too, so "out" holds each state twice.
//
// The measured window is one of publish time: publishers count the states they stamp inside it,
// subscribers count the states stamped inside it that reach them (waiting BENCH_GRACE_MS after it
// for the late ones), so delivered/expected is exact, not cut by where the window falls. Both
// variants are set up once and measured in alternating rounds (one variant idle while the other
// runs), so a change in the machine's load hits both; the figures are medians over the rounds.
// Latency is publish-to-receipt on one machine clock, per state; "through Redis" is a state whose
// publisher is on the other hub.
// Publishers and subscribers are bare SignalR JSON sockets that scan records instead of parsing
// them (as bench/hub-states.ts), so the load generator stays light on a 2-core machine.
import { execFile, fork, type ChildProcess } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import { promisify } from 'node:util';
import WebSocket from 'ws';
import { PROTOCOL_VERSION, type AgentState } from '@cam/protocol';
import { startRedis, type TestRedis } from '@cam/testing';
import { startHubProcess, type HubProcess } from './lib/hub-process';
import { LightClient } from './lib/light-client';
import { median } from './lib/stats';

const SELF = fileURLToPath(import.meta.url);
const SECONDS = Number(process.env.BENCH_SECONDS ?? 4);
const WARMUP = Number(process.env.BENCH_WARMUP ?? 2);
const AGENTS = Number(process.env.BENCH_AGENTS ?? 1000);
const SUBSCRIBERS = Number(process.env.BENCH_SUBSCRIBERS ?? 10);
const PUBLISHERS = Number(process.env.BENCH_PUBLISHERS ?? 4);
const GRACE_MS = Number(process.env.BENCH_GRACE_MS ?? 1500);
const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 3);
const HZ = 10;
const RS = '\u001e';
const now = () => performance.timeOrigin + performance.now();
const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));
const run = promisify(execFile);

type Control = { type: 'go' } | { type: 'window'; from: number; to: number } | { type: 'report' } | { type: 'stop' };

// ---------------------------------------------------------------- latency histogram

/** 0.1 ms buckets up to 10 s; sent to the orchestrator as its non-empty buckets only. */
class Histogram {
  readonly buckets = new Uint32Array(100_000);
  add(ms: number): void {
    this.buckets[Math.min(this.buckets.length - 1, Math.max(0, Math.round(ms * 10)))]++;
  }
  sparse(): [number, number][] {
    const out: [number, number][] = [];
    for (let i = 0; i < this.buckets.length; i++) if (this.buckets[i] > 0) out.push([i, this.buckets[i]]);
    return out;
  }
}

function merge(parts: [number, number][][]): Map<number, number> {
  const m = new Map<number, number>();
  for (const part of parts) for (const [i, n] of part) m.set(i, (m.get(i) ?? 0) + n);
  return m;
}

function quantileOf(h: Map<number, number>, q: number): number {
  const entries = [...h.entries()].sort((a, b) => a[0] - b[0]);
  const total = entries.reduce((n, [, c]) => n + c, 0);
  if (total === 0) return Number.NaN;
  let seen = 0;
  for (const [i, c] of entries) {
    seen += c;
    if (seen >= q * total) return i / 10;
  }
  return entries[entries.length - 1][0] / 10;
}

// ---------------------------------------------------------------- publishers

/** Agent ids carry their publisher's hub (`h<hub>p<publisher>-<i>`), so a subscriber tells local from remote. */
function fleet(p: number, hubs: number, count: number): string[] {
  return Array.from({ length: count }, (_, i) => `h${p % hubs}p${p}-${i}`);
}

function stateOf(id: string, seq: number, t: number): AgentState {
  const a = seq / 50;
  return { id, seq, t, position: [Math.cos(a) * 500, Math.sin(a) * 500, 120], velocity: [-Math.sin(a) * 10, Math.cos(a) * 10, 0], attitude: [0, 0.05, a], mode: 'waypoint' };
}

async function publishers(urls: string[], count: number, agents: number): Promise<void> {
  const perPublisher = Math.ceil(agents / count);
  const conns = await Promise.all(
    Array.from({ length: count }, async (_, p) => {
      const c = await LightClient.connect(urls[p % urls.length]);
      const ownerId = `cluster-pub-${p}`;
      const hello = await c.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'external' }]);
      if (hello.error) throw new Error(`Hello: ${hello.error}`);
      const ids = fleet(p, urls.length, perPublisher);
      for (let start = 0; start < ids.length; start += 250) {
        const answers = await Promise.all(
          ids.slice(start, start + 250).map((id) => c.invoke('Announce', [{ id, type: 'vtol', ownerId, ownerKind: 'external', name: id, state: stateOf(id, 0, now() / 1000) }])),
        );
        const failed = answers.find((a) => a.error);
        if (failed) throw new Error(`Announce: ${failed.error}`);
      }
      return { c, ids };
    }),
  );
  // Idle between rounds: ping, or the hub's client timeout closes the connections (and its agents go).
  setInterval(() => conns.forEach(({ c }) => c.ping()), 5_000).unref();
  let window = { from: Infinity, to: -Infinity };
  let sent = 0;
  let timer: NodeJS.Timeout | undefined;
  let seq = 0;
  process.on('message', (m: Control) => {
    if (m.type === 'go' && !timer) {
      timer = setInterval(() => {
        seq++;
        // One stamp per tick for every state of it: the subscribers attribute each state to the window by it.
        const t = now() / 1000;
        const tMs = t * 1000; // as the subscribers compute it from the JSON, so both agree at the edges
        for (const { c, ids } of conns) {
          c.send('PublishStates', [{ states: ids.map((id) => stateOf(id, seq, t)) }]);
          if (tMs >= window.from && tMs < window.to) sent += ids.length;
        }
      }, 1000 / HZ);
    }
    if (m.type === 'window') {
      window = { from: m.from, to: m.to };
      sent = 0;
    }
    if (m.type === 'report') process.send!({ type: 'report', sent, closed: conns.filter(({ c }) => c.closed).length });
    if (m.type === 'stop' && timer) {
      clearInterval(timer);
      timer = undefined;
    }
  });
  process.send!({ type: 'ready' });
}

// ---------------------------------------------------------------- subscribers

interface SubReport {
  hub: number;
  /** States stamped inside the window that arrived. */
  delivered: number;
  closed: boolean;
  local: [number, number][];
  remote: [number, number][];
}

class Recorder {
  delivered = 0;
  closed = false;
  local = new Histogram();
  remote = new Histogram();
  constructor(readonly hub: number) {}
  reset(): void {
    this.delivered = 0;
    this.local = new Histogram();
    this.remote = new Histogram();
  }
}

let window = { from: Infinity, to: -Infinity };

/** Counts every state in an AgentStateBatch record: its id (the publisher's hub) and its stamp `t`. */
function scan(record: string, rec: Recorder, at: number): void {
  for (let i = record.indexOf('"id":"h'); i >= 0; i = record.indexOf('"id":"h', i + 7)) {
    const hub = record.charCodeAt(i + 7) - 48;
    const tAt = record.indexOf('"t":', i);
    if (tAt < 0) return;
    const tMs = Number.parseFloat(record.slice(tAt + 4, tAt + 30)) * 1000;
    if (!(tMs >= window.from && tMs < window.to)) continue;
    rec.delivered++;
    (hub === rec.hub ? rec.local : rec.remote).add(at - tMs);
  }
}

async function subscriberSocket(url: string, k: number, rec: Recorder): Promise<void> {
  const res = await fetch(`${url}/hub/negotiate?negotiateVersion=1`, { method: 'POST', signal: AbortSignal.timeout(10_000) });
  const { connectionToken } = (await res.json()) as { connectionToken: string };
  const ws = new WebSocket(`${url.replace(/^http/, 'ws')}/hub?id=${connectionToken}`, { perMessageDeflate: false });
  await new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject));
  ws.on('close', () => (rec.closed = true));
  let buffer = '';
  const answers: string[] = [];
  ws.on('message', (data) => {
    const at = now();
    buffer += data.toString();
    let start = 0;
    let end: number;
    while ((end = buffer.indexOf(RS, start)) >= 0) {
      const record = buffer.slice(start, end);
      start = end + 1;
      if (record.startsWith('{"type":1,"target":"AgentStateBatch"')) scan(record, rec, at);
      else if (record.startsWith('{"type":3')) answers.push(record);
    }
    buffer = buffer.slice(start);
  });
  ws.send(JSON.stringify({ protocol: 'json', version: 1 }) + RS);
  ws.send(JSON.stringify({ type: 1, invocationId: '1', target: 'Hello', arguments: [{ protocolVersion: PROTOCOL_VERSION, ownerId: `cluster-sub-${k}`, ownerKind: 'external' }] }) + RS);
  ws.send(JSON.stringify({ type: 1, invocationId: '2', target: 'Subscribe', arguments: [{ topics: ['AgentState'], batched: true }] }) + RS);
  const deadline = Date.now() + 30_000;
  while (answers.length < 2 && Date.now() < deadline) await sleep(20);
  const failed = answers.find((a) => a.includes('"error"'));
  if (answers.length < 2 || failed) throw new Error(`subscriber ${k}: ${failed ?? 'no answer to Hello and Subscribe within 30 s'}`);
  // Keep the hub's client timeout satisfied: subscribers send nothing else.
  setInterval(() => ws.send(JSON.stringify({ type: 6 }) + RS), 5_000).unref();
}

async function subscribers(urls: string[], count: number): Promise<void> {
  const recorders = Array.from({ length: count }, (_, k) => new Recorder(k % urls.length));
  await Promise.all(recorders.map((rec, k) => subscriberSocket(urls[k % urls.length], k, rec)));
  process.on('message', (m: Control) => {
    if (m.type === 'window') {
      window = { from: m.from, to: m.to };
      for (const r of recorders) r.reset();
    }
    if (m.type === 'report') {
      const subs: SubReport[] = recorders.map((r) => ({ hub: r.hub, delivered: r.delivered, closed: r.closed, local: r.local.sparse(), remote: r.remote.sparse() }));
      process.send!({ type: 'report', subs });
    }
  });
  process.send!({ type: 'ready' });
}

// ---------------------------------------------------------------- orchestration

function forkRole(args: string[]): Promise<ChildProcess> {
  const child = fork(SELF, args, { execArgv: ['--import', 'tsx'], stdio: ['ignore', 'inherit', 'inherit', 'ipc'] });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${args[0]} not ready within 120 s`)), 120_000);
    child.on('message', (m: { type: string }) => {
      if (m.type !== 'ready') return;
      clearTimeout(timer);
      resolve(child);
    });
    child.once('exit', (code) => code !== 0 && code !== null && reject(new Error(`${args[0]} exited with ${code}`)));
  });
}

function ask<T>(child: ChildProcess): Promise<T> {
  return new Promise((resolve) => {
    const on = (m: { type: string }) => {
      if (m.type !== 'report') return;
      child.off('message', on);
      resolve(m as T);
    };
    child.on('message', on);
    child.send({ type: 'report' } satisfies Control);
  });
}

/** CPU time (user + system) of a process so far, ms. */
function cpuMs(pid: number): number {
  const stat = readFileSync(`/proc/${pid}/stat`, 'utf8');
  const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
  return (Number(f[11]) + Number(f[12])) * 10;
}

async function redisInfo(redis: TestRedis, section: string): Promise<Record<string, string>> {
  const { stdout } = await run('redis-cli', ['-p', String(redis.port), 'INFO', section]);
  const out: Record<string, string> = {};
  for (const line of stdout.split(/\r?\n/)) {
    const at = line.indexOf(':');
    if (at > 0) out[line.slice(0, at)] = line.slice(at + 1);
  }
  return out;
}

interface RedisCounters {
  input: number;
  output: number;
  commands: number;
  /** Calls per command name (those run inside scripts included). */
  calls: Map<string, number>;
}

async function redisCounters(redis: TestRedis): Promise<RedisCounters> {
  const s = await redisInfo(redis, 'stats');
  const calls = new Map<string, number>();
  for (const [key, value] of Object.entries(await redisInfo(redis, 'commandstats'))) {
    const n = /(?:^|,)calls=(\d+)/.exec(value);
    if (key.startsWith('cmdstat_') && n) calls.set(key.slice('cmdstat_'.length), Number(n[1]));
  }
  return { input: Number(s.total_net_input_bytes), output: Number(s.total_net_output_bytes), commands: Number(s.total_commands_processed), calls };
}

/** A counter of the hub's /metrics, summed over its labels (NaN when the hub does not have it). */
async function metric(hub: HubProcess, name: string): Promise<number> {
  try {
    const text = await (await fetch(`${hub.url}/metrics`, { signal: AbortSignal.timeout(5_000) })).text();
    const values = text.split('\n').filter((l) => l.startsWith(`${name}{`) || l.startsWith(`${name} `)).map((l) => Number(l.slice(l.lastIndexOf(' ') + 1)));
    return values.length ? values.reduce((a, b) => a + b, 0) : Number.NaN;
  } catch {
    return Number.NaN;
  }
}

interface HubFigures {
  cpuPercent: number;
  /** Hub CPU per state it delivered to its own subscribers, µs. */
  cpuUsPerDelivery: number;
  delivered: number;
}

interface RedisFigures {
  cpuPercent: number;
  cpuUsPerDelivery: number;
  inPerState: number;
  outPerState: number;
  commandsPerSec: number;
  /** Calls per second by command name. */
  calls: Record<string, number>;
}

interface Outcome {
  sent: number;
  delivered: number;
  deliveredPerSec: number;
  ratio: number;
  p50: number;
  p99: number;
  local: { p50: number; p99: number; count: number };
  remote: { p50: number; p99: number; count: number };
  hubs: HubFigures[];
  /** All server processes (hubs and redis-server) together. */
  cpuUsPerDelivery: number;
  redis?: RedisFigures;
}

/** One variant's processes, started once and measured in several rounds. */
interface Setup {
  name: string;
  hubs: HubProcess[];
  redis?: TestRedis;
  redisPid: number;
  subs: ChildProcess;
  pubs: ChildProcess;
  stop(): Promise<void>;
}

async function setUp(name: string, hubCount: 1 | 2): Promise<Setup> {
  const redis = hubCount > 1 ? await startRedis() : undefined;
  const hubs: HubProcess[] = [];
  const children: ChildProcess[] = [];
  const stop = async () => {
    for (const c of children) c.kill('SIGTERM');
    await Promise.all(hubs.map((h) => h.stop()));
    await redis?.stop();
  };
  try {
    const redisPid = redis ? Number((await redisInfo(redis, 'server')).process_id) : 0;
    for (let h = 0; h < hubCount; h++) {
      hubs.push(await startHubProcess({ CAM_MAX_AGENTS_PER_OWNER: String(AGENTS), ...(redis ? { CAM_REDIS_URL: redis.url } : {}) }));
    }
    const urls = hubs.map((h) => h.url).join(',');
    const subs = await forkRole(['subscribers', urls, String(SUBSCRIBERS)]);
    children.push(subs);
    const pubs = await forkRole(['publishers', urls, String(PUBLISHERS), String(AGENTS)]);
    children.push(pubs);
    // A first run, unmeasured, so that no round measures freshly started processes.
    pubs.send({ type: 'go' } satisfies Control);
    await sleep(WARMUP * 1000);
    pubs.send({ type: 'stop' } satisfies Control);
    return { name, hubs, ...(redis ? { redis } : {}), redisPid, subs, pubs, stop };
  } catch (error) {
    await stop();
    throw error;
  }
}

/** One round: publish, warm up, measure a window of publish time, wait for the late states, stop. */
async function measure(setup: Setup): Promise<Outcome> {
  const { hubs, redis, redisPid, subs, pubs } = setup;
  pubs.send({ type: 'go' } satisfies Control);
  await sleep(WARMUP * 1000);
  // The window starts a little ahead, so both load generators know it before it opens.
  const from = now() + 200;
  const to = from + SECONDS * 1000;
  for (const c of [subs, pubs]) c.send({ type: 'window', from, to } satisfies Control);
  await sleep(from - now());
  const cpu0 = hubs.map((h) => cpuMs(h.pid));
  const redisCpu0 = redis ? cpuMs(redisPid) : 0;
  const counters0 = redis ? await redisCounters(redis) : undefined;
  await sleep(to - now());
  const cpu1 = hubs.map((h) => cpuMs(h.pid));
  const redisCpu1 = redis ? cpuMs(redisPid) : 0;
  const counters1 = redis ? await redisCounters(redis) : undefined;
  await sleep(GRACE_MS);
  for (const h of hubs) if (!h.alive()) throw new Error(`${setup.name}: a hub process exited during the run`);
  const { sent, closed } = await ask<{ sent: number; closed: number }>(pubs);
  if (closed > 0) throw new Error(`${setup.name}: ${closed} publisher connection(s) closed during the run`);
  const { subs: got } = await ask<{ subs: SubReport[] }>(subs);
  pubs.send({ type: 'stop' } satisfies Control);
  if (got.some((r) => r.closed)) throw new Error(`${setup.name}: a subscriber's connection closed during the run`);

  const count = (r: SubReport) => r.delivered;
  const delivered = got.reduce((n, r) => n + count(r), 0);
  const local = merge(got.map((r) => r.local));
  const remote = merge(got.map((r) => r.remote));
  const all = merge([...local.entries(), ...remote.entries()].map((e) => [e]));
  const size = (h: Map<number, number>) => [...h.values()].reduce((a, b) => a + b, 0);
  const elapsedMs = SECONDS * 1000;
  const hubFigures = hubs.map((_, h): HubFigures => {
    const mine = got.filter((r) => r.hub === h).reduce((n, r) => n + count(r), 0);
    const used = cpu1[h] - cpu0[h];
    return { cpuPercent: (used / elapsedMs) * 100, cpuUsPerDelivery: (used * 1000) / mine, delivered: mine };
  });
  const serverCpuMs = cpu1.reduce((n, c, h) => n + c - cpu0[h], 0) + (redisCpu1 - redisCpu0);
  let redisFigures: RedisFigures | undefined;
  if (counters0 && counters1) {
    const calls: Record<string, number> = {};
    for (const [c, n] of counters1.calls) calls[c] = (n - (counters0.calls.get(c) ?? 0)) / (elapsedMs / 1000);
    redisFigures = {
      cpuPercent: ((redisCpu1 - redisCpu0) / elapsedMs) * 100,
      cpuUsPerDelivery: ((redisCpu1 - redisCpu0) * 1000) / delivered,
      inPerState: (counters1.input - counters0.input) / sent,
      outPerState: (counters1.output - counters0.output) / sent,
      commandsPerSec: (counters1.commands - counters0.commands) / (elapsedMs / 1000),
      calls,
    };
  }
  return {
    sent,
    delivered,
    deliveredPerSec: delivered / SECONDS,
    ratio: delivered / (sent * SUBSCRIBERS),
    p50: quantileOf(all, 0.5),
    p99: quantileOf(all, 0.99),
    local: { p50: quantileOf(local, 0.5), p99: quantileOf(local, 0.99), count: size(local) },
    remote: { p50: quantileOf(remote, 0.5), p99: quantileOf(remote, 0.99), count: size(remote) },
    hubs: hubFigures,
    cpuUsPerDelivery: (serverCpuMs * 1000) / delivered,
    ...(redisFigures ? { redis: redisFigures } : {}),
  };
}

/** The median of every number over rounds of the same shape (keys missing in a round count as absent). */
function medianOf<T>(values: T[]): T {
  const first = values[0] as unknown;
  if (typeof first === 'number') return median(values as number[]) as T;
  if (Array.isArray(first)) return first.map((_, i) => medianOf(values.map((v) => (v as unknown[])[i]))) as T;
  if (first && typeof first === 'object') {
    const keys = new Set(values.flatMap((v) => Object.keys(v as object)));
    const out: Record<string, unknown> = {};
    for (const k of keys) out[k] = medianOf(values.map((v) => (v as Record<string, unknown>)[k]).filter((x) => x !== undefined));
    return out as T;
  }
  return first as T;
}

const ms = (x: number) => (Number.isFinite(x) ? `${x.toFixed(1)} ms` : 'n/a');
const n = (x: number) => Math.round(x).toLocaleString('en-US');
const x = (a: number, b: number | undefined) => (b ? ` (${(a / b).toFixed(2)}x)` : '');

function print(name: string, r: Outcome, base?: Outcome): void {
  console.log(`  ${name}`);
  console.log(
    `    delivered/expected ${r.ratio.toFixed(4)} (all rounds: ${n(r.delivered)} of ${n(r.sent * SUBSCRIBERS)}, ${n(r.sent)} states published x ${SUBSCRIBERS}); ` +
      `${n(r.deliveredPerSec)} delivered/s (median; nominal ${n(AGENTS * HZ * SUBSCRIBERS)})`,
  );
  console.log(`    publish-to-receipt p50 ${ms(r.p50)}${x(r.p50, base?.p50)}  p99 ${ms(r.p99)}${x(r.p99, base?.p99)}`);
  if (r.remote.count > 0) {
    console.log(
      `      same process (${n(r.local.count)} states) p50 ${ms(r.local.p50)} p99 ${ms(r.local.p99)}; ` +
        `through Redis (${n(r.remote.count)}) p50 ${ms(r.remote.p50)} p99 ${ms(r.remote.p99)}`,
    );
  }
  r.hubs.forEach((h, i) =>
    console.log(
      `    hub ${i + 1}: CPU ${h.cpuPercent.toFixed(0)}%, ${h.cpuUsPerDelivery.toFixed(2)} µs per delivery${x(h.cpuUsPerDelivery, base?.hubs[0].cpuUsPerDelivery)} (${n(h.delivered)} deliveries in all rounds)`,
    ),
  );
  if (r.redis) {
    const top = Object.entries(r.redis.calls).filter(([, c]) => c > 0).sort((a, b) => b[1] - a[1]).slice(0, 6);
    console.log(
      `    redis-server: CPU ${r.redis.cpuPercent.toFixed(0)}%, ${r.redis.cpuUsPerDelivery.toFixed(2)} µs per delivery; ` +
        `${r.redis.inPerState.toFixed(0)} bytes in and ${r.redis.outPerState.toFixed(0)} bytes out per state`,
    );
    console.log(`      ${n(r.redis.commandsPerSec)} commands/s, counting those run inside scripts: ${top.map(([c, k]) => `${c} ${n(k)}/s`).join(', ')}`);
  }
  console.log(`    all server processes: ${r.cpuUsPerDelivery.toFixed(2)} µs CPU per delivery${x(r.cpuUsPerDelivery, base?.cpuUsPerDelivery)}`);
}

async function main(): Promise<void> {
  const [role, ...args] = process.argv.slice(2);
  if (role === 'publishers') return publishers(args[0].split(','), Number(args[1]), Number(args[2]));
  if (role === 'subscribers') return subscribers(args[0].split(','), Number(args[1]));
  const started = performance.now();
  console.log(`load average ${loadavg().map((l) => l.toFixed(1)).join(' ')} on ${cpus().length} cores`);
  console.log(
    `cluster: ${AGENTS} agents at ${HZ} Hz from ${PUBLISHERS} publisher connections, ${SUBSCRIBERS} subscribers of every state (JSON AgentStateBatch); ` +
      `${ROUNDS} rounds of each variant, alternating, ${WARMUP} s warm-up and ${SECONDS} s measured each`,
  );
  const names = ['1 process, memory store', `2 processes over one Redis (${PUBLISHERS / 2} publishers and ${SUBSCRIBERS / 2} subscribers on each)`];
  const setups: Setup[] = [];
  try {
    setups.push(await setUp(names[0], 1));
    setups.push(await setUp(names[1], 2));
    const rounds: [Outcome, Outcome][] = [];
    for (let r = 0; r < ROUNDS; r++) {
      const single = await measure(setups[0]);
      const cluster = await measure(setups[1]);
      rounds.push([single, cluster]);
      console.log(
        `  round ${r + 1}: memory p50 ${ms(single.p50)} p99 ${ms(single.p99)} delivered/expected ${single.ratio.toFixed(4)}; ` +
          `Redis p50 ${ms(cluster.p50)} p99 ${ms(cluster.p99)} delivered/expected ${cluster.ratio.toFixed(4)}; p99 ratio ${(cluster.p99 / single.p99).toFixed(2)}x; ` +
          `hub CPU ${single.hubs.map((h) => `${h.cpuPercent.toFixed(0)}%`).join(' ')} vs ${cluster.hubs.map((h) => `${h.cpuPercent.toFixed(0)}%`).join(' ')} + redis ${cluster.redis?.cpuPercent.toFixed(0)}%`,
      );
    }
    // Medians of every figure, but the counts and delivered/expected are the rounds' totals.
    const summary = (outcomes: Outcome[]): Outcome => {
      const sent = outcomes.reduce((k, o) => k + o.sent, 0);
      const delivered = outcomes.reduce((k, o) => k + o.delivered, 0);
      const m = medianOf(outcomes);
      return { ...m, sent, delivered, ratio: delivered / (sent * SUBSCRIBERS), hubs: m.hubs.map((h, i) => ({ ...h, delivered: outcomes.reduce((k, o) => k + o.hubs[i].delivered, 0) })) };
    };
    const single = summary(rounds.map((r) => r[0]));
    const cluster = summary(rounds.map((r) => r[1]));
    console.log(`medians over ${ROUNDS} rounds (ratios against the single process; load average now ${loadavg()[0].toFixed(1)}):`);
    print(names[0], single);
    print(names[1], cluster, single);
    const missed = await Promise.all(setups[1].hubs.map((h) => metric(h, 'cam_backplane_missed_total')));
    console.log(`  backplane messages missed (sequence gaps, /metrics cam_backplane_missed_total, whole run): ${missed.map((k, i) => `hub ${i + 1} ${k}`).join(', ')}`);
    const batches = await Promise.all(setups[1].hubs.map((h) => metric(h, 'cam_messages_in_total{topic="AgentStateBatch"}')));
    const reads = await Promise.all(setups[1].hubs.map((h) => metric(h, 'cam_redis_owner_reads_total')));
    const resets = await Promise.all(setups[1].hubs.map((h) => metric(h, 'cam_redis_owner_cache_resets_total')));
    console.log(
      `  state batches checked against Redis, not the owner cache (whole run, with the announcements' first batches): ` +
        setups[1].hubs.map((_, i) => `hub ${i + 1} ${n(reads[i])} of ${n(batches[i])} (cache emptied ${n(resets[i])} times)`).join(', '),
    );
    const p99Ratio = median(rounds.map(([s, c]) => c.p99 / s.p99));
    const missing = rounds.reduce((k, [s, c]) => k + (s.sent * SUBSCRIBERS - s.delivered) + (c.sent * SUBSCRIBERS - c.delivered), 0);
    const missingCluster = rounds.reduce((k, [, c]) => k + (c.sent * SUBSCRIBERS - c.delivered), 0);
    console.log(`  cluster p99 / single-process p99: ${p99Ratio.toFixed(2)}x (median of the rounds' ratios)`);
    console.log(
      `  aim (everything delivered, p99 within 2x of the single process): ${missingCluster === 0 && p99Ratio <= 2 ? 'met' : 'NOT met'} ` +
        `(states not delivered within ${GRACE_MS} ms: ${missingCluster} over Redis, ${missing - missingCluster} in the single process; p99 ${p99Ratio.toFixed(2)}x); ` +
        `total ${((performance.now() - started) / 1000).toFixed(0)} s`,
    );
  } finally {
    for (const s of setups) await s.stop();
  }
}

main().catch((error) => {
  console.error(error);
  process.exit(1);
});
