// State fan-out through the CAM hub, next to a raw `ws` fan-out baseline in the same run.
//
//   node --import tsx bench/hub-states.ts            (or: npm run bench -- hub-states)
//   BENCH_SECONDS=5 BENCH_WARMUP=2 BENCH_SUBSCRIBERS=10 BENCH_PUBLISHERS=5 to change the shape
//
// Agents publish at 10 Hz from 5 publisher connections in one process (each sends its agents' states
// as PublishStates batches of up to 1,000); 10 subscriber connections in another process receive
// every state. The hub runs in its own process, sampled through /proc for CPU and memory. Latency
// is publish-to-receipt on one machine clock. Publishers and subscribers are SignalR JSON clients on
// bare WebSockets, so the load generator costs the same as the baseline's: a raw ws server that
// forwards the same kind of pre-serialized frames (one AgentStateBatch invocation per batch) to 10
// plain ws clients, with no validation, registry, queues or SignalR on the server. One scenario
// uses the official client (@cam/client) as subscriber instead.
import { fork, spawn, type ChildProcess } from 'node:child_process';
import { readFileSync } from 'node:fs';
import net from 'node:net';
import { cpus, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import WebSocket, { WebSocketServer } from 'ws';
import { CamClient } from '@cam/client';
import { PROTOCOL_VERSION, type AgentState, type AgentStateBatch } from '@cam/protocol';

const SELF = fileURLToPath(import.meta.url);
const ROOT = fileURLToPath(new URL('..', import.meta.url));
const SECONDS = Number(process.env.BENCH_SECONDS ?? 5);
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
  add(ms: number, count = 1): void {
    const i = Math.min(this.buckets.length - 1, Math.max(0, Math.round(ms * 10)));
    this.buckets[i] += count;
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

  /** `count` states stamped `t` (s): one publisher tick stamps all its states within microseconds. */
  gotCount(count: number, t: number): void {
    if (!measuring || count === 0) return;
    const at = now();
    const second = Math.floor((at - measureStart) / 1000);
    this.perSecond[second] = (this.perSecond[second] ?? 0) + count;
    this.histogram.add(at - t * 1000, count);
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

/**
 * States in one JSON hub message, and the `t` of the first, without parsing it: the bare-socket
 * subscribers (hub and baseline alike) scan instead of JSON.parse, so one process can take 10
 * connections' worth of traffic and the measurement is of the servers, not of the load generator.
 */
function scanStates(record: string): { count: number; t: number } {
  let count = 0;
  for (let at = record.indexOf('"seq":'); at >= 0; at = record.indexOf('"seq":', at + 6)) count++;
  const tAt = record.indexOf('"t":');
  return { count, t: tAt >= 0 ? Number.parseFloat(record.slice(tAt + 4, tAt + 40)) : Number.NaN };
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

/** A SignalR JSON connection on a bare WebSocket: the same load generator as the raw baseline. */
class SignalRSocket {
  private buffer = '';
  private nextId = 1;
  private readonly pending = new Map<string, (error?: string) => void>();
  /** States arrived (AgentState or AgentStateBatch), scanned, not parsed. */
  onStates: (count: number, t: number) => void = () => {};

  private constructor(private readonly ws: WebSocket) {
    ws.on('message', (data) => {
      this.buffer += data.toString();
      let end: number;
      let start = 0;
      while ((end = this.buffer.indexOf(RS, start)) >= 0) {
        const record = this.buffer.slice(start, end);
        start = end + 1;
        if (record.startsWith('{"type":1,"target":"AgentState')) {
          const { count, t } = scanStates(record);
          this.onStates(count, t);
          continue;
        }
        const m = JSON.parse(record) as { type: number; invocationId?: string; error?: string };
        if (m.type === 3 && m.invocationId) this.pending.get(m.invocationId)?.(m.error);
      }
      this.buffer = this.buffer.slice(start);
    });
    // Keep the hub's client timeout satisfied.
    setInterval(() => ws.send(JSON.stringify({ type: 6 }) + RS), 5_000).unref();
  }

  static async open(url: string): Promise<SignalRSocket> {
    const res = await fetch(`${url}/negotiate?negotiateVersion=1`, { method: 'POST' });
    const { connectionToken } = (await res.json()) as { connectionToken: string };
    const ws = new WebSocket(`${url.replace(/^http/, 'ws')}?id=${connectionToken}`, { perMessageDeflate: false });
    await new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject));
    const handshake = new Promise((resolve) => ws.once('message', resolve));
    ws.send(JSON.stringify({ protocol: 'json', version: 1 }) + RS);
    await handshake;
    return new SignalRSocket(ws);
  }

  invoke(target: string, arg: unknown): Promise<void> {
    const invocationId = String(this.nextId++);
    const done = new Promise<void>((resolve, reject) =>
      this.pending.set(invocationId, (error) => (error ? reject(new Error(`${target}: ${error}`)) : resolve())),
    );
    this.ws.send(JSON.stringify({ type: 1, invocationId, target, arguments: [arg] }) + RS);
    return done;
  }

  /** Fire-and-forget (no completion), as the raw publishers send. */
  sendText(text: string): void {
    this.ws.send(text);
  }
}

async function hubPublishers(url: string, publishers: number, perPublisher: number): Promise<void> {
  const sockets = await Promise.all(
    Array.from({ length: publishers }, async (_, p) => {
      const socket = await SignalRSocket.open(url);
      const ownerId = `bench-pub-${p}`;
      await socket.invoke('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'external' });
      await Promise.all(
        agentIds(p, perPublisher).map((id) =>
          socket.invoke('Announce', { id, type: 'vtol', ownerId, ownerKind: 'external', name: id, state: makeState(id, 0) }),
        ),
      );
      return socket;
    }),
  );
  const fleets = sockets.map((_, p) => agentIds(p, perPublisher));
  ticker((seq) => {
    sockets.forEach((socket, p) => {
      const ids = fleets[p];
      for (let start = 0; start < ids.length; start += 1000) {
        const batch: AgentStateBatch = { states: ids.slice(start, start + 1000).map((id) => makeState(id, seq)) };
        socket.sendText(JSON.stringify({ type: 1, target: 'PublishStates', arguments: [batch] }) + RS);
      }
    });
  });
  send({ type: 'ready' });
}

async function hubSubscribers(url: string, count: number, batched: boolean): Promise<void> {
  const recorders: Recorder[] = [];
  await Promise.all(
    Array.from({ length: count }, async (_, i) => {
      const socket = await SignalRSocket.open(url);
      const recorder = new Recorder();
      recorders.push(recorder);
      socket.onStates = (count, t) => recorder.gotCount(count, t);
      await socket.invoke('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId: `bench-sub-${i}`, ownerKind: 'external' });
      await socket.invoke('Subscribe', { topics: ['AgentState'], batched });
    }),
  );
  reportFor(recorders);
  send({ type: 'ready' });
}

/** The official client as a subscriber (heavier per message than the bare sockets above). */
async function clientSubscribers(url: string, count: number): Promise<void> {
  const recorders: Recorder[] = [];
  await Promise.all(
    Array.from({ length: count }, async (_, i) => {
      const client = await CamClient.connect({ url, ownerId: `bench-client-${i}`, ownerKind: 'external', logLevel: 'error' });
      const recorder = new Recorder();
      recorders.push(recorder);
      client.on('AgentStateBatch', (b) => recorder.got(b.states));
      await client.subscribe({ topics: ['AgentState'], batched: true });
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
        for (const record of data.toString().split(RS)) {
          if (record.length === 0) continue;
          const { count, t } = scanStates(record);
          recorder.gotCount(count, t);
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

async function scenario(name: string, kind: 'hub' | 'client' | 'raw', agents: number, batched: boolean): Promise<Result> {
  const port = await freePort();
  const server =
    kind !== 'raw'
      ? await startServer(process.execPath, ['--import', 'tsx', SELF, 'hub-server', String(port)], {}, /listening on/)
      : await startServer(process.execPath, ['--import', 'tsx', SELF, 'raw-server', String(port)], {}, /listening on/);
  const url = kind !== 'raw' ? `http://127.0.0.1:${port}/hub` : `ws://127.0.0.1:${port}`;
  progress(`${name}: server up`);
  const children: ChildProcess[] = [];
  try {
    const subscribers = await forkRole(
      kind === 'hub'
        ? ['hub-subscribers', url, String(SUBSCRIBERS), batched ? '1' : '0']
        : kind === 'client'
          ? ['client-subscribers', url, String(SUBSCRIBERS)]
          : ['raw-subscribers', url, String(SUBSCRIBERS)],
    );
    children.push(subscribers);
    progress(`${name}: subscribers ready`);
    const perPublisher = Math.ceil(agents / PUBLISHERS);
    const publishers = await forkRole([kind !== 'raw' ? 'hub-publishers' : 'raw-publishers', url, String(PUBLISHERS), String(perPublisher)]);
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
  // BENCH_ONLY=<text> runs only the scenarios whose name contains it (baselines lose their ratio).
  const only = process.env.BENCH_ONLY;
  const run = async (name: string, kind: 'hub' | 'client' | 'raw', agents: number, batched: boolean, base?: Result) => {
    if (only && !name.includes(only)) return undefined;
    const result = await scenario(name, kind, agents, batched);
    results.push([result, base]);
    return result;
  };
  const raw1k = await run('raw ws fan-out, 1k agents', 'raw', 1000, true);
  await run('hub, 1k agents, batched', 'hub', 1000, true, raw1k);
  await run('hub, 1k agents, one per state', 'hub', 1000, false, raw1k);
  await run('hub, 1k, official-client subscribers', 'client', 1000, true, raw1k);
  const raw5k = await run('raw ws fan-out, 5k agents', 'raw', 5000, true);
  await run('hub, 5k agents, batched', 'hub', 5000, true, raw5k);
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
  case 'hub-server': {
    // The hub alone (no embedded workers or web app), in-memory registry.
    const { startHub } = await import('../apps/hub/src/server');
    const hub = await startHub({ port: Number(args[0]), host: '127.0.0.1' });
    console.log(`CAM hub listening on ${hub.url}`);
    break;
  }
  case 'raw-server':
    await rawServer(Number(args[0]));
    break;
  case 'hub-publishers':
    await hubPublishers(args[0], Number(args[1]), Number(args[2]));
    break;
  case 'hub-subscribers':
    await hubSubscribers(args[0], Number(args[1]), args[2] === '1');
    break;
  case 'client-subscribers':
    await clientSubscribers(args[0], Number(args[1]));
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
