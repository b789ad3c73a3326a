// State fan-out through the CAM hub, next to a raw `ws` fan-out baseline in the same run.
//
//   node --import tsx bench/hub-states.ts            (or: npm run bench -- hub-states)
//   BENCH_SECONDS=8 BENCH_WARMUP=2 BENCH_SUBSCRIBERS=10 BENCH_PUBLISHERS=5 to change the shape
//
// Agents publish at 10 Hz from 5 publisher connections (each a CamClient that batches its agents'
// states into PublishStates) in one process; 10 subscriber connections in another process receive
// every state. The hub runs in its own process, sampled through /proc for CPU and memory. Latency is publish-to-receipt on one machine
// clock. The baseline is a raw ws server that forwards the same kind of pre-serialized SignalR
// frames (one AgentStateBatch invocation per publisher tick) to 10 plain ws clients, with no
// validation, registry, queues or SignalR framing on the server.
import { fork, spawn, type ChildProcess } from 'node:child_process';
import { readFileSync } from 'node:fs';
import net from 'node:net';
import { cpus, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import WebSocket, { WebSocketServer } from 'ws';
import { CamClient } from '@cam/client';
import type { AgentState, AgentStateBatch } from '@cam/protocol';

const SELF = fileURLToPath(import.meta.url);
const ROOT = fileURLToPath(new URL('..', import.meta.url));
const SECONDS = Number(process.env.BENCH_SECONDS ?? 8);
const WARMUP = Number(process.env.BENCH_WARMUP ?? 2);
const SUBSCRIBERS = Number(process.env.BENCH_SUBSCRIBERS ?? 10);
const PUBLISHERS = Number(process.env.BENCH_PUBLISHERS ?? 5);
const HZ = 10;
const RS = '\u001e';

/** Wall-clock ms with sub-ms resolution, comparable across processes of one machine. */
const now = () => performance.timeOrigin + performance.now();

// ---------------------------------------------------------------- child roles

type Control = { type: 'go' } | { type: 'measure' } | { type: 'report' } | { type: 'stop' };
type Report = { type: 'report'; connections: { perSecond: number[]; histogram: number[] }[] };

/** Latency histogram: 0.1 ms buckets up to 10 s. */
class Histogram {
  readonly buckets = new Uint32Array(100_000);
  add(ms: number): void {
    const i = Math.min(this.buckets.length - 1, Math.max(0, Math.round(ms * 10)));
    this.buckets[i]++;
  }
}

function quantile(buckets: ArrayLike<number>, q: number): number {
  let total = 0;
  for (let i = 0; i < buckets.length; i++) total += buckets[i];
  if (total === 0) return Number.NaN;
  let seen = 0;
  for (let i = 0; i < buckets.length; i++) {
    seen += buckets[i];
    if (seen >= q * total) return i / 10;
  }
  return buckets.length / 10;
}

function send(message: unknown): void {
  process.send!(message);
}

/** Per connection: counts per second and a latency histogram, once told to measure. */
class Recorder {
  readonly perSecond: number[] = [];
  readonly histogram = new Histogram();
  got(states: readonly { t: number }[]): void {
    if (!measuring) return;
    const at = now();
    const second = Math.floor((at - measureStart) / 1000);
    this.perSecond[second] = (this.perSecond[second] ?? 0) + states.length;
    for (const s of states) this.histogram.add(at - s.t * 1000);
  }
}

let measuring = false;
let measureStart = 0;

/** Answers the orchestrator's measure/report for the recorders of this process. */
function reportFor(recorders: Recorder[]): void {
  process.on('message', (c: Control) => {
    if (c.type === 'measure') {
      measuring = true;
      measureStart = now();
    } else if (c.type === 'report') {
      measuring = false;
      send({
        type: 'report',
        connections: recorders.map((r) => ({ perSecond: Array.from(r.perSecond, (n) => n ?? 0), histogram: Array.from(r.histogram.buckets) })),
      } satisfies Report);
    }
  });
}

function agentIds(publisher: number, count: number): string[] {
  return Array.from({ length: count }, (_, i) => `p${publisher}-a${i}`);
}

function makeState(id: string, seq: number): AgentState {
  const angle = seq / 50;
  return {
    id,
    seq,
    t: now() / 1000,
    position: [Math.cos(angle) * 500, Math.sin(angle) * 500, 120],
    velocity: [-Math.sin(angle) * 10, Math.cos(angle) * 10, 0],
    attitude: [0, 0.05, angle],
    mode: 'waypoint',
  };
}

/** Calls `tick` at HZ once 'go' arrives, until 'stop'. */
function ticker(tick: (seq: number) => void): void {
  let timer: NodeJS.Timeout | undefined;
  let seq = 0;
  process.on('message', (c: Control) => {
    if (c.type === 'go' && !timer) timer = setInterval(() => tick(++seq), 1000 / HZ);
    if (c.type === 'stop' && timer) clearInterval(timer);
  });
}

async function hubPublishers(url: string, publishers: number, perPublisher: number): Promise<void> {
  const clients = await Promise.all(
    Array.from({ length: publishers }, (_, p) =>
      CamClient.connect({ url, ownerId: `bench-pub-${p}`, ownerKind: 'external', logLevel: 'error' }),
    ),
  );
  const fleets = clients.map((_, p) => agentIds(p, perPublisher));
  await Promise.all(
    clients.map(async (client, p) => {
      for (const id of fleets[p]) {
        await client.announce({ id, type: 'vtol', ownerId: `bench-pub-${p}`, ownerKind: 'external', name: id, state: makeState(id, 0) });
      }
    }),
  );
  ticker((seq) => {
    clients.forEach((client, p) => client.publishStates(fleets[p].map((id) => makeState(id, seq))));
  });
  send({ type: 'ready' });
}

async function hubSubscribers(url: string, count: number, batched: boolean): Promise<void> {
  const recorders: Recorder[] = [];
  await Promise.all(
    Array.from({ length: count }, async (_, i) => {
      const client = await CamClient.connect({ url, ownerId: `bench-sub-${i}`, ownerKind: 'external', logLevel: 'error' });
      const recorder = new Recorder();
      recorders.push(recorder);
      if (batched) client.on('AgentStateBatch', (b) => recorder.got(b.states));
      else client.on('AgentState', (s) => recorder.got([s]));
      await client.subscribe({ topics: ['AgentState'], batched });
    }),
  );
  reportFor(recorders);
  send({ type: 'ready' });
}

async function rawPublishers(url: string, publishers: number, perPublisher: number): Promise<void> {
  const sockets = await Promise.all(
    Array.from({ length: publishers }, async () => {
      const ws = new WebSocket(`${url}/pub`, { perMessageDeflate: false });
      await new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject));
      return ws;
    }),
  );
  const fleets = sockets.map((_, p) => agentIds(p, perPublisher));
  ticker((seq) => {
    sockets.forEach((ws, p) => {
      const ids = fleets[p];
      for (let start = 0; start < ids.length; start += 1000) {
        const batch: AgentStateBatch = { states: ids.slice(start, start + 1000).map((id) => makeState(id, seq)) };
        ws.send(JSON.stringify({ type: 1, target: 'AgentStateBatch', arguments: [batch] }) + RS);
      }
    });
  });
  send({ type: 'ready' });
}

async function rawSubscribers(url: string, count: number): Promise<void> {
  const recorders: Recorder[] = [];
  await Promise.all(
    Array.from({ length: count }, async () => {
      const ws = new WebSocket(`${url}/sub`, { perMessageDeflate: false });
      const recorder = new Recorder();
      recorders.push(recorder);
      ws.on('message', (data) => {
        for (const frame of data.toString().split(RS)) {
          if (frame.length === 0) continue;
          const m = JSON.parse(frame) as { arguments: [AgentStateBatch] };
          recorder.got(m.arguments[0].states);
        }
      });
      await new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject));
    }),
  );
  reportFor(recorders);
  send({ type: 'ready' });
}

/** The baseline server: forwards every publisher frame, as received, to every subscriber. */
async function rawServer(port: number): Promise<void> {
  const subscribers = new Set<WebSocket>();
  const wss = new WebSocketServer({ port, host: '127.0.0.1', perMessageDeflate: false });
  wss.on('connection', (ws, req) => {
    if (req.url === '/sub') {
      subscribers.add(ws);
      ws.on('close', () => subscribers.delete(ws));
      return;
    }
    ws.on('message', (data, isBinary) => {
      for (const s of subscribers) s.send(data, { binary: isBinary });
    });
  });
  await new Promise((resolve) => wss.once('listening', resolve));
  console.log(`raw fan-out listening on ${port}`);
}

// ---------------------------------------------------------------- orchestration

interface ProcStat {
  cpuMs: number;
  rssBytes: number;
}

const TICK_MS = 1000 / 100; // USER_HZ is 100 on Linux

function procStat(pid: number): ProcStat {
  const stat = readFileSync(`/proc/${pid}/stat`, 'utf8');
  const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
  const cpuMs = (Number(fields[11]) + Number(fields[12])) * TICK_MS;
  const status = readFileSync(`/proc/${pid}/status`, 'utf8');
  const rss = Number(/VmRSS:\s+(\d+) kB/.exec(status)?.[1] ?? 0) * 1024;
  return { cpuMs, rssBytes: rss };
}

async function freePort(): Promise<number> {
  const server = net.createServer();
  await new Promise<void>((resolve) => server.listen(0, '127.0.0.1', resolve));
  const port = (server.address() as net.AddressInfo).port;
  await new Promise<void>((resolve) => server.close(() => resolve()));
  return port;
}

/** Starts a process and resolves once its stdout prints a line matching `ready`. */
function startServer(command: string, args: string[], env: NodeJS.ProcessEnv, ready: RegExp): Promise<ChildProcess> {
  const child = spawn(command, args, { cwd: ROOT, env: { ...process.env, ...env }, stdio: ['ignore', 'pipe', 'inherit'] });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${args.join(' ')} did not start within 20 s`)), 20_000);
    let out = '';
    child.stdout!.on('data', (chunk: Buffer) => {
      out += chunk.toString();
      if (ready.test(out)) {
        clearTimeout(timer);
        resolve(child);
      }
    });
    child.once('exit', (code) => reject(new Error(`${args.join(' ')} exited with ${code}`)));
  });
}

function forkRole(args: string[]): Promise<ChildProcess> {
  const child = fork(SELF, args, { execArgv: ['--import', 'tsx'], stdio: ['ignore', 'inherit', 'inherit', 'ipc'] });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${args.join(' ')} not ready within 60 s`)), 60_000);
    child.on('message', (m: { type: string }) => {
      if (m.type === 'ready') {
        clearTimeout(timer);
        resolve(child);
      }
    });
    child.once('exit', (code) => code !== 0 && reject(new Error(`${args.join(' ')} exited with ${code}`)));
  });
}

function ask(child: ChildProcess): Promise<Report> {
  return new Promise((resolve) => {
    const on = (m: Report) => {
      if (m.type !== 'report') return;
      child.off('message', on);
      resolve(m);
    };
    child.on('message', on);
    child.send({ type: 'report' } satisfies Control);
  });
}

function median(values: number[]): number {
  const v = values.filter((x) => Number.isFinite(x)).sort((a, b) => a - b);
  if (v.length === 0) return Number.NaN;
  const m = v.length >> 1;
  return v.length % 2 ? v[m] : (v[m - 1] + v[m]) / 2;
}

interface Result {
  name: string;
  agents: number;
  deliveriesPerSec: number;
  expectedPerSec: number;
  p50: number;
  p99: number;
  cpuPercent: number;
  rssMb: number;
}

async function scenario(name: string, kind: 'hub' | 'raw', agents: number, batched: boolean): Promise<Result> {
  const port = await freePort();
  const server =
    kind === 'hub'
      ? await startServer(process.execPath, ['--import', 'tsx', 'apps/hub/src/main.ts'], { PORT: String(port), HOST: '127.0.0.1' }, /listening on/)
      : await startServer(process.execPath, ['--import', 'tsx', SELF, 'raw-server', String(port)], {}, /listening on/);
  const url = kind === 'hub' ? `http://127.0.0.1:${port}/hub` : `ws://127.0.0.1:${port}`;
  progress(`${name}: server up`);
  const children: ChildProcess[] = [];
  try {
    const subscribers = await forkRole(
      kind === 'hub' ? ['hub-subscribers', url, String(SUBSCRIBERS), batched ? '1' : '0'] : ['raw-subscribers', url, String(SUBSCRIBERS)],
    );
    children.push(subscribers);
    progress(`${name}: subscribers ready`);
    const perPublisher = Math.ceil(agents / PUBLISHERS);
    const publishers = await forkRole([kind === 'hub' ? 'hub-publishers' : 'raw-publishers', url, String(PUBLISHERS), String(perPublisher)]);
    children.push(publishers);
    progress(`${name}: publishers ready`);
    publishers.send({ type: 'go' } satisfies Control);
    await new Promise((r) => setTimeout(r, WARMUP * 1000));
    subscribers.send({ type: 'measure' } satisfies Control);
    const cpuSamples: number[] = [];
    const rssSamples: number[] = [];
    let last = procStat(server.pid!);
    let lastAt = performance.now();
    for (let s = 0; s < SECONDS; s++) {
      await new Promise((r) => setTimeout(r, 1000));
      const stat = procStat(server.pid!);
      const at = performance.now();
      cpuSamples.push(((stat.cpuMs - last.cpuMs) / (at - lastAt)) * 100);
      rssSamples.push(stat.rssBytes);
      last = stat;
      lastAt = at;
    }
    const report = await ask(subscribers);
    publishers.send({ type: 'stop' } satisfies Control);
    // Whole seconds only: the last bucket is cut short by the report.
    const seconds = Math.max(1, SECONDS - 1);
    const totals = Array.from({ length: seconds }, (_, i) => report.connections.reduce((n, r) => n + (r.perSecond[i] ?? 0), 0));
    const p50s = report.connections.map((r) => quantile(r.histogram, 0.5));
    const p99s = report.connections.map((r) => quantile(r.histogram, 0.99));
    return {
      name,
      agents: perPublisher * PUBLISHERS,
      deliveriesPerSec: median(totals),
      expectedPerSec: perPublisher * PUBLISHERS * HZ * SUBSCRIBERS,
      p50: median(p50s),
      p99: median(p99s),
      cpuPercent: median(cpuSamples),
      rssMb: median(rssSamples) / 1024 / 1024,
    };
  } finally {
    for (const c of children) c.kill('SIGKILL');
    progress(`${name}: done`);
    server.kill('SIGTERM');
    await new Promise((r) => server.once('exit', r));
  }
}

function progress(message: string): void {
  if (process.env.BENCH_VERBOSE) console.error(`  .. ${message}`);
}

function row(r: Result, base?: Result): string {
  const ratio = (a: number, b: number | undefined) => (b ? ` (${(a / b).toFixed(2)}x)` : '');
  return [
    r.name.padEnd(34),
    String(r.agents).padStart(6),
    `${Math.round(r.deliveriesPerSec)}/${r.expectedPerSec}`.padStart(16) + ratio(r.deliveriesPerSec, base?.deliveriesPerSec).padEnd(9),
    `${r.p50.toFixed(1)} ms`.padStart(9) + ratio(r.p50, base?.p50).padEnd(9),
    `${r.p99.toFixed(1)} ms`.padStart(9) + ratio(r.p99, base?.p99).padEnd(9),
    `${r.cpuPercent.toFixed(0)}%`.padStart(6) + ratio(r.cpuPercent, base?.cpuPercent).padEnd(9),
    `${r.rssMb.toFixed(0)} MB`.padStart(7),
  ].join(' ');
}

async function main(): Promise<void> {
  const started = performance.now();
  console.log(
    `hub-states: ${PUBLISHERS} publisher and ${SUBSCRIBERS} subscriber connections, ${HZ} Hz, ${cpus().length} CPUs, load ${loadavg()[0].toFixed(1)}, ` +
      `${WARMUP} s warm-up, ${SECONDS} s measured per scenario; medians over seconds (throughput, CPU, memory) and over subscribers (latency)`,
  );
  const results: [Result, Result | undefined][] = [];
  if (process.env.BENCH_ONLY === 'hub') {
    results.push([await scenario('hub, 1k agents, batched', 'hub', 1000, true), undefined]);
    for (const [r] of results) console.log(row(r));
    return;
  }
  const raw1k = await scenario('raw ws fan-out, 1k agents', 'raw', 1000, true);
  results.push([raw1k, undefined]);
  results.push([await scenario('hub, 1k agents, batched', 'hub', 1000, true), raw1k]);
  results.push([await scenario('hub, 1k agents, one per state', 'hub', 1000, false), raw1k]);
  const raw5k = await scenario('raw ws fan-out, 5k agents', 'raw', 5000, true);
  results.push([raw5k, undefined]);
  results.push([await scenario('hub, 5k agents, batched', 'hub', 5000, true), raw5k]);
  console.log(
    `${'scenario'.padEnd(34)} ${'agents'.padStart(6)} ${'deliveries/s got/expected'.padStart(25)} ${'p50'.padStart(18)} ${'p99'.padStart(18)} ${'server CPU'.padStart(15)} ${'RSS'.padStart(7)}`,
  );
  for (const [r, base] of results) console.log(row(r, base));
  console.log(`(ratios against the raw ws fan-out with the same agents; total ${((performance.now() - started) / 1000).toFixed(0)} s)`);
}

const [role, ...args] = process.argv.slice(2);
switch (role) {
  case undefined:
    await main();
    break;
  case 'raw-server':
    await rawServer(Number(args[0]));
    break;
  case 'hub-publishers':
    await hubPublishers(args[0], Number(args[1]), Number(args[2]));
    break;
  case 'hub-subscribers':
    await hubSubscribers(args[0], Number(args[1]), args[2] === '1');
    break;
  case 'raw-publishers':
    await rawPublishers(args[0], Number(args[1]), Number(args[2]));
    break;
  case 'raw-subscribers':
    await rawSubscribers(args[0], Number(args[1]));
    break;
  default:
    throw new Error(`hub-states: unknown role '${role}'`);
}
