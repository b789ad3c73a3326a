// Broadcast fan-out through the hub's /diag hub with N official @microsoft/signalr Node clients
// (WebSockets, JSON), against a baseline in the same run: a bare WebSocket server
// (bench/lib/raw-fanout-server.ts) that frames each received message once and writes those same
// bytes to N bare `ws` clients, one coalesced write per socket per event-loop turn. One sender
// offers small (~100 byte) messages at a fixed rate; every receiver timestamps arrival against the
// send time carried inside the message (one clock: all clients live in this process, each server
// in its own child process).
//
// Run: node --import tsx bench/broadcast-fanout.ts
// Env: BENCH_NS (default "10,50,200"), BENCH_SECONDS (measured send time per round, default 3),
//      BENCH_DELIVERIES (offered deliveries per second, default 20000: the send rate is this / N),
//      BENCH_REPS (rounds per N and implementation, alternating raw and SignalR, default 2).
// Each figure is the median over the rounds. Prints a table with the ratio SignalR / raw per N and
// writes bench/results/broadcast-fanout.json (every round included).
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { performance } from 'node:perf_hooks';
import * as signalR from '@microsoft/signalr';
import WebSocket from 'ws';
import { spawnReady, type ReadyChild } from './lib/child';
import { median, quantile } from './lib/stats';

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const NS = (process.env.BENCH_NS ?? '10,50,200').split(',').map((s) => Number(s.trim()));
const SECONDS = Number(process.env.BENCH_SECONDS ?? 3);
const DELIVERIES = Number(process.env.BENCH_DELIVERIES ?? 20_000);
const REPS = Number(process.env.BENCH_REPS ?? 2);
const WARMUP_MS = 1_000;
const DRAIN_MS = 3_000;
const CONNECT_TIMEOUT_MS = 20_000;
const PAD = 'x'.repeat(40);

for (const [name, v] of [['BENCH_SECONDS', SECONDS], ['BENCH_DELIVERIES', DELIVERIES], ['BENCH_REPS', REPS], ...NS.map((n) => ['BENCH_NS', n] as const)] as const) {
  if (!Number.isFinite(v) || v <= 0) {
    console.error(`${name} must be positive numbers, got '${v}'.`);
    process.exit(2);
  }
}

/** What one receiver sees. `t` is the sender's performance.now() at send time. */
interface Payload {
  run: number;
  seq: number;
  t: number;
  pad: string;
}

interface Figures {
  sent: number;
  expected: number;
  delivered: number;
  /** Deliveries per second, from the first measured send to the last measured arrival. */
  deliveredPerSec: number;
  p50Ms: number;
  p99Ms: number;
  maxMs: number;
  /** Receivers that lost their connection during the run. */
  disconnected: number;
  /** CPU time over the measured phase and its drain, in % of one core: the server child, and this process (clients). */
  serverCpuPct: number;
  clientCpuPct: number;
  /** CPU microseconds per delivery: less sensitive to a busy machine than rates and latencies. */
  serverCpuUsPerDelivery: number;
  clientCpuUsPerDelivery: number;
}

/** Counts deliveries of the measured phase across all receivers. */
class Tally {
  latencies: number[] = [];
  lastArrival = 0;
  disconnected = 0;
  private waiters: Array<() => void> = [];
  constructor(readonly run: number) {}

  onPayload(p: Payload): void {
    if (p.run !== this.run) return; // warm-up or an earlier run
    const now = performance.now();
    this.latencies.push(now - p.t);
    this.lastArrival = now;
    const waiters = this.waiters;
    this.waiters = [];
    for (const w of waiters) w();
  }

  /** Resolves when `count` deliveries arrived, or after `timeoutMs`. */
  async reach(count: number, timeoutMs: number): Promise<void> {
    const deadline = performance.now() + timeoutMs;
    while (this.latencies.length < count && performance.now() < deadline) {
      await new Promise<void>((resolve) => {
        const timer = setTimeout(resolve, 50);
        this.waiters.push(() => {
          clearTimeout(timer);
          resolve();
        });
      });
    }
  }
}

interface Sender {
  send(payload: Payload): void;
}

/** Sends at `ratePerSec` for `ms`, in small bursts on a 5 ms tick; returns the sent count and start. */
async function offer(sender: Sender, run: number, ratePerSec: number, ms: number): Promise<{ sent: number; start: number }> {
  const start = performance.now();
  let sent = 0;
  await new Promise<void>((resolve) => {
    const tick = (): void => {
      const elapsed = performance.now() - start;
      const due = Math.min(Math.floor((elapsed * ratePerSec) / 1000), Math.floor((ms * ratePerSec) / 1000));
      while (sent < due) sender.send({ run, seq: sent++, t: performance.now(), pad: PAD });
      if (elapsed >= ms) resolve();
      else setTimeout(tick, 5);
    };
    tick();
  });
  return { sent, start };
}

/** CPU time (user + system) of another process so far, in ms, from /proc (Linux); NaN elsewhere. */
function childCpuMs(pid: number | undefined): number {
  if (pid === undefined) return Number.NaN;
  try {
    const stat = readFileSync(`/proc/${pid}/stat`, 'utf8');
    const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
    return ((Number(fields[11]) + Number(fields[12])) * 1000) / CLOCK_TICKS;
  } catch {
    return Number.NaN;
  }
}
const CLOCK_TICKS = 100; // USER_HZ on Linux

function ownCpuMs(): number {
  const u = process.cpuUsage();
  return (u.user + u.system) / 1000;
}

async function measure(
  sender: Sender,
  tally: Tally,
  receivers: number,
  ratePerSec: number,
  serverPid: number | undefined,
): Promise<Figures> {
  await offer(sender, tally.run - 1, ratePerSec, WARMUP_MS); // run - 1: ignored by the tally
  const cpu0 = { server: childCpuMs(serverPid), client: ownCpuMs(), wall: performance.now() };
  const { sent, start } = await offer(sender, tally.run, ratePerSec, SECONDS * 1000);
  const expected = sent * receivers;
  await tally.reach(expected, DRAIN_MS);
  const wall = performance.now() - cpu0.wall;
  const serverCpu = childCpuMs(serverPid) - cpu0.server;
  const clientCpu = ownCpuMs() - cpu0.client;
  const delivered = tally.latencies.length;
  const span = Math.max(tally.lastArrival - start, SECONDS * 1000);
  return {
    sent,
    expected,
    delivered,
    deliveredPerSec: delivered / (span / 1000),
    p50Ms: median(tally.latencies),
    p99Ms: quantile(tally.latencies, 0.99),
    maxMs: quantile(tally.latencies, 1),
    disconnected: tally.disconnected,
    serverCpuPct: (serverCpu / wall) * 100,
    clientCpuPct: (clientCpu / wall) * 100,
    serverCpuUsPerDelivery: (serverCpu * 1000) / Math.max(1, tally.latencies.length),
    clientCpuUsPerDelivery: (clientCpu * 1000) / Math.max(1, tally.latencies.length),
  };
}

async function inBatches<T>(count: number, batch: number, make: (i: number) => Promise<T>): Promise<T[]> {
  const out: T[] = [];
  for (let i = 0; i < count; i += batch) {
    out.push(...(await Promise.all(Array.from({ length: Math.min(batch, count - i) }, (_, j) => make(i + j)))));
  }
  return out;
}

function withTimeout<T>(p: Promise<T>, ms: number, what: string): Promise<T> {
  let timer: NodeJS.Timeout | undefined;
  return Promise.race([
    p.finally(() => clearTimeout(timer)),
    new Promise<T>((_, reject) => {
      timer = setTimeout(() => reject(new Error(`${what} took more than ${ms} ms`)), ms);
    }),
  ]);
}

// --- SignalR: the hub in a child process, official clients here ----------------------------------

async function signalrRound(hubUrl: string, serverPid: number | undefined, n: number, run: number, ratePerSec: number): Promise<Figures> {
  const tally = new Tally(run);
  const build = (): signalR.HubConnection =>
    new signalR.HubConnectionBuilder()
      .withUrl(`${hubUrl}/diag`, { transport: signalR.HttpTransportType.WebSockets, skipNegotiation: true })
      .configureLogging(signalR.LogLevel.None)
      .build();
  const receivers = await withTimeout(
    inBatches(n, 50, async () => {
      const c = build();
      c.on('Broadcast', (p: Payload) => tally.onPayload(p));
      c.onclose(() => tally.disconnected++);
      await c.start();
      return c;
    }),
    CONNECT_TIMEOUT_MS,
    `connecting ${n} SignalR clients`,
  );
  const senderConnection = build();
  senderConnection.on('Broadcast', () => {}); // it receives its own broadcasts too
  await senderConnection.start();
  const sender: Sender = {
    send: (p) => void senderConnection.send('Broadcast', p).catch(() => {}),
  };
  try {
    return await measure(sender, tally, n, ratePerSec, serverPid);
  } finally {
    await withTimeout(
      Promise.all([...receivers, senderConnection].map((c) => c.stop())),
      10_000,
      'stopping SignalR clients',
    ).catch((e: Error) => console.error(e.message));
  }
}

// --- Raw: the bare WebSocket server in a child process, bare ws clients here ------------------------------

function openRaw(url: string, onFrame?: (data: Buffer) => void): Promise<WebSocket> {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(url, { perMessageDeflate: false });
    ws.once('open', () => resolve(ws));
    ws.once('error', reject);
    if (onFrame) ws.on('message', (data) => onFrame(data as Buffer));
  });
}

async function rawRound(rawUrl: string, serverPid: number | undefined, n: number, run: number, ratePerSec: number): Promise<Figures> {
  const tally = new Tally(run);
  const receivers = await withTimeout(
    inBatches(n, 50, async () => {
      const ws = await openRaw(rawUrl, (data) => {
        // the very bytes a SignalR client gets: one JSON record, 0x1E-terminated
        const record = JSON.parse(data.toString('utf8', 0, data.length - 1)) as { arguments: [Payload] };
        tally.onPayload(record.arguments[0]);
      });
      ws.on('close', () => tally.disconnected++);
      return ws;
    }),
    CONNECT_TIMEOUT_MS,
    `connecting ${n} raw clients`,
  );
  const senderSocket = await openRaw(rawUrl);
  const sender: Sender = {
    send: (p) => senderSocket.send(`${JSON.stringify({ type: 1, target: 'Broadcast', arguments: [p] })}\x1e`),
  };
  try {
    return await measure(sender, tally, n, ratePerSec, serverPid);
  } finally {
    const all = [...receivers, senderSocket];
    await withTimeout(
      Promise.all(all.map((ws) => new Promise<void>((resolve) => (ws.readyState === ws.CLOSED ? resolve() : (ws.once('close', () => resolve()), ws.close()))))),
      10_000,
      'closing raw clients',
    ).catch((e: Error) => {
      console.error(e.message);
      for (const ws of all) ws.terminate();
    });
  }
}

// --- the run -------------------------------------------------------------------------------------

async function freePort(): Promise<number> {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const port = (s.address() as { port: number }).port;
      s.close(() => resolve(port));
    });
  });
}

/** Field by field median over rounds. */
function medianFigures(rounds: Figures[]): Figures {
  const m = (pick: (f: Figures) => number): number => median(rounds.map(pick));
  return {
    sent: m((f) => f.sent),
    expected: m((f) => f.expected),
    delivered: m((f) => f.delivered),
    deliveredPerSec: m((f) => f.deliveredPerSec),
    p50Ms: m((f) => f.p50Ms),
    p99Ms: m((f) => f.p99Ms),
    maxMs: m((f) => f.maxMs),
    disconnected: Math.max(...rounds.map((f) => f.disconnected)),
    serverCpuPct: m((f) => f.serverCpuPct),
    clientCpuPct: m((f) => f.clientCpuPct),
    serverCpuUsPerDelivery: m((f) => f.serverCpuUsPerDelivery),
    clientCpuUsPerDelivery: m((f) => f.clientCpuUsPerDelivery),
  };
}

function fmt(x: number, digits = 1): string {
  return Number.isFinite(x) ? x.toFixed(digits) : '-';
}

async function main(): Promise<void> {
  const started = performance.now();
  const children: ReadyChild[] = [];
  const stopAll = async (): Promise<void> => {
    await Promise.all(children.map((c) => c.stop()));
  };
  process.once('SIGINT', () => void stopAll().then(() => process.exit(130)));
  try {
    const port = await freePort();
    const hub = await spawnReady(process.execPath, ['--import', 'tsx', 'apps/hub/src/main.ts'], {
      cwd: ROOT,
      env: { ...process.env, CAM_DIAG: '1', HOST: '127.0.0.1', PORT: String(port) },
      ready: /CAM hub listening on (\S+)/,
      timeoutMs: 30_000,
      name: 'the hub',
    });
    children.push(hub);
    const raw = await spawnReady(process.execPath, ['--import', 'tsx', 'bench/lib/raw-fanout-server.ts'], {
      cwd: ROOT,
      env: process.env,
      ready: /RAW fan-out listening on (\S+)/,
      timeoutMs: 30_000,
      name: 'the raw WebSocket server',
    });
    children.push(raw);

    const rows: Array<{
      n: number;
      ratePerSec: number;
      signalr: Figures;
      raw: Figures;
      ratio: number;
      p50Ratio: number;
      serverCpuRatio: number;
      rounds: { signalr: Figures[]; raw: Figures[] };
    }> = [];
    let run = 10;
    for (const n of NS) {
      const ratePerSec = Math.max(1, Math.round(DELIVERIES / n));
      const rounds = { signalr: [] as Figures[], raw: [] as Figures[] };
      // alternate the two so that a slow spell on this machine hits both alike
      for (let rep = 0; rep < REPS; rep++) {
        rounds.raw.push(await rawRound(raw.value, raw.child.pid, n, (run += 2), ratePerSec));
        rounds.signalr.push(await signalrRound(hub.value, hub.child.pid, n, (run += 2), ratePerSec));
      }
      const sr = medianFigures(rounds.signalr);
      const rw = medianFigures(rounds.raw);
      rows.push({
        n,
        ratePerSec,
        signalr: sr,
        raw: rw,
        ratio: sr.deliveredPerSec / rw.deliveredPerSec,
        p50Ratio: sr.p50Ms / rw.p50Ms,
        serverCpuRatio: sr.serverCpuUsPerDelivery / rw.serverCpuUsPerDelivery,
        rounds,
      });
      console.log(`N=${n} done (${fmt((performance.now() - started) / 1000)} s)`);
    }

    const header = ['N', 'send/s', 'impl', 'delivered', 'of', 'deliv/s', 'p50 ms', 'p99 ms', 'max ms', 'lost conns', 'server cpu%', 'client cpu%', 'server us/deliv', 'client us/deliv'];
    const lines: string[][] = [];
    for (const r of rows) {
      for (const [impl, f] of [['signalr', r.signalr], ['raw ws', r.raw]] as const) {
        lines.push([
          String(r.n), String(r.ratePerSec), impl, String(f.delivered), String(f.expected),
          fmt(f.deliveredPerSec, 0), fmt(f.p50Ms, 2), fmt(f.p99Ms, 2), fmt(f.maxMs, 2), String(f.disconnected),
          fmt(f.serverCpuPct, 0), fmt(f.clientCpuPct, 0), fmt(f.serverCpuUsPerDelivery, 2), fmt(f.clientCpuUsPerDelivery, 2),
        ]);
      }
    }
    const widths = header.map((h, i) => Math.max(h.length, ...lines.map((l) => l[i].length)));
    const show = (cells: string[]): string => cells.map((c, i) => c.padStart(widths[i])).join('  ');
    const size = JSON.stringify({ type: 1, target: 'Broadcast', arguments: [{ run: 99, seq: 9999, t: 12345.678, pad: PAD }] }).length + 1;
    console.log(`\nbroadcast fan-out: ~${size} byte frames, ${SECONDS} s per round, offered ${DELIVERIES} deliveries/s, median of ${REPS} rounds`);
    console.log(show(header));
    for (const l of lines) console.log(show(l));
    console.log('\nSignalR / raw ws: delivered rate ratio, p50 latency factor, server CPU per delivery factor');
    for (const r of rows) {
      console.log(`  N=${String(r.n).padStart(3)}: rate ${fmt(r.ratio, 3)}  p50 latency x${fmt(r.p50Ratio, 2)}  server CPU/delivery x${fmt(r.serverCpuRatio, 2)}`);
    }

    const out = path.join(ROOT, 'bench', 'results');
    mkdirSync(out, { recursive: true });
    writeFileSync(
      path.join(out, 'broadcast-fanout.json'),
      JSON.stringify(
        {
          benchmark: 'broadcast-fanout',
          date: new Date().toISOString(),
          node: process.version,
          seconds: SECONDS,
          offeredDeliveriesPerSec: DELIVERIES,
          reps: REPS,
          rows,
        },
        null,
        2,
      ) + '\n',
    );
    console.log(`\nwrote bench/results/broadcast-fanout.json (${fmt((performance.now() - started) / 1000)} s in all)`);
  } finally {
    await stopAll();
  }
}

main().then(
  () => process.exit(0),
  (e: Error) => {
    console.error(e.stack ?? e.message);
    process.exit(1);
  },
);
