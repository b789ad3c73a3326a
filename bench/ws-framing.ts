// WebSocket framing of a broadcast: the hub's transport writing frames pre-encoded once (ws's own
// WebSocket.Sender.frame() once per message, the same bytes through every socket's sender) against
// the baseline in the same run, the same transport on plain `ws.send` (framed by ws per receiver).
// A third row, for reference, is the path these replaced: frames built by hand and written straight
// to ws's private TCP socket, corked for the rest of the tick.
//
// One process is the server and is measured (its CPU time); the N receivers live in a child process.
// Each round broadcasts M JSON Invocation messages (~120 bytes) to every receiver, in bursts of B
// per event-loop turn, each message serialized once through Outbound (as the hub does), and waits
// until the child has received all N x M. Rounds alternate between the paths, so that a slow spell on
// this machine hits each alike; figures are medians over the rounds.
//
// Run: npm run bench -- ws-framing
// Env: BENCH_N receivers (default 100), BENCH_MESSAGES per round (default 1000), BENCH_BURST messages per
//      event-loop turn (default 10), BENCH_REPS rounds per path (default 5).
// Prints a table and the ratios; writes bench/results/ws-framing.json (every round included).
import { fork, type ChildProcess } from 'node:child_process';
import { mkdirSync, writeFileSync } from 'node:fs';
import type { AddressInfo, Socket } from 'node:net';
import path from 'node:path';
import { performance } from 'node:perf_hooks';
import { fileURLToPath } from 'node:url';
import WebSocket, { WebSocketServer } from 'ws';
import { systemClock } from '../apps/hub/src/signalr/clock';
import { MessageType } from '../apps/hub/src/signalr/messages';
import { Outbound, type Framer } from '../apps/hub/src/signalr/outbound';
import { jsonProtocol } from '../apps/hub/src/signalr/protocols/json';
import { WebSocketTransport } from '../apps/hub/src/signalr/transports/websocket';
import { median } from './lib/stats';

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const SELF = fileURLToPath(import.meta.url);
const N = Number(process.env.BENCH_N ?? 100);
const MESSAGES = Number(process.env.BENCH_MESSAGES ?? 1000);
const BURST = Number(process.env.BENCH_BURST ?? 10);
const REPS = Number(process.env.BENCH_REPS ?? 5);
const ROUND_TIMEOUT_MS = 60_000;
const PAD = 'x'.repeat(40);

type PathName = 'ws.send' | 'pre-encoded' | 'hand-framed' | 'ws.send, no cork';
const PATHS: PathName[] = ['ws.send', 'pre-encoded', 'hand-framed', 'ws.send, no cork'];

type ToChild = { type: 'connect'; url: string; n: number } | { type: 'expect'; total: number };
type ToParent = { type: 'connected' } | { type: 'received'; total: number } | { type: 'error'; message: string };

// --- the receivers (child process) ---------------------------------------------------------------

async function receivers(): Promise<void> {
  const send = (m: ToParent): void => void process.send!(m);
  let count = 0;
  let expected = Number.POSITIVE_INFINITY;
  const sockets: WebSocket[] = [];
  const onMessage = (): void => {
    if (++count === expected) {
      send({ type: 'received', total: count });
      count = 0;
      expected = Number.POSITIVE_INFINITY;
    }
  };
  process.on('message', (m: ToChild) => {
    if (m.type === 'expect') {
      expected = m.total;
      return;
    }
    void (async () => {
      try {
        for (let i = 0; i < m.n; i++) {
          const ws = new WebSocket(m.url, { perMessageDeflate: false });
          ws.on('message', onMessage);
          await new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject));
          sockets.push(ws);
        }
        send({ type: 'connected' });
      } catch (e) {
        send({ type: 'error', message: (e as Error).message });
      }
    })();
  });
  process.on('disconnect', () => {
    for (const ws of sockets) ws.terminate();
    process.exit(0);
  });
}

// --- the reference path: hand framing into ws's private socket, corked per tick ------------------

const handFramer: Framer = {
  key: ':hand',
  frame(payload: Buffer, binary: boolean): Buffer {
    const n = payload.length;
    const header = n < 126 ? 2 : n < 65536 ? 4 : 10;
    const out = Buffer.allocUnsafe(header + n);
    out[0] = binary ? 0x82 : 0x81;
    if (n < 126) out[1] = n;
    else if (n < 65536) {
      out[1] = 126;
      out.writeUInt16BE(n, 2);
    } else {
      out[1] = 127;
      out.writeBigUInt64BE(BigInt(n), 2);
    }
    payload.copy(out, header);
    return out;
  },
};

class CorkedWriter {
  private corked = false;
  private readonly socket: Socket;
  constructor(private readonly ws: WebSocket) {
    this.socket = (ws as unknown as { _socket: Socket })._socket;
  }
  canWrite(): boolean {
    return this.ws.bufferedAmount < 256 * 1024;
  }
  write(bytes: Buffer): void {
    if (!this.corked) {
      this.corked = true;
      this.socket.cork();
      process.nextTick(() => {
        this.corked = false;
        this.socket.uncork();
      });
    }
    this.socket.write(bytes);
  }
}

// --- the server (this process) -------------------------------------------------------------------

interface Writer {
  readonly framer: Framer | undefined;
  canWrite(): boolean;
  write(bytes: Buffer, binary: boolean): void;
}

interface Round {
  path: PathName;
  ms: number;
  cpuMs: number;
  deliveries: number;
}

function waitFor<T extends ToParent['type']>(child: ChildProcess, type: T, what: string): Promise<Extract<ToParent, { type: T }>> {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${what}: nothing within ${ROUND_TIMEOUT_MS} ms`)), ROUND_TIMEOUT_MS);
    const onMessage = (m: ToParent): void => {
      if (m.type === 'error') {
        clearTimeout(timer);
        child.off('message', onMessage);
        reject(new Error(`${what}: ${m.message}`));
      } else if (m.type === type) {
        clearTimeout(timer);
        child.off('message', onMessage);
        resolve(m as Extract<ToParent, { type: T }>);
      }
    };
    child.on('message', onMessage);
  });
}

const turn = (): Promise<void> => new Promise((resolve) => setImmediate(resolve));

async function round(child: ChildProcess, name: PathName, writers: Writer[], seq: { n: number }): Promise<Round> {
  const total = writers.length * MESSAGES;
  child.send({ type: 'expect', total } satisfies ToChild);
  const done = waitFor(child, 'received', `${name} round`);
  const cpu0 = process.cpuUsage();
  const t0 = performance.now();
  for (let sent = 0; sent < MESSAGES; ) {
    // A socket that holds 256 KiB unsent gets nothing more until it drains (the hub queues instead).
    while (writers.some((w) => !w.canWrite())) await turn();
    for (let b = 0; b < BURST && sent < MESSAGES; b++, sent++) {
      const out = new Outbound({ type: MessageType.Invocation, target: 'Broadcast', arguments: [{ seq: seq.n++, t: performance.now(), pad: PAD }] });
      for (const w of writers) w.write(out.bytes(jsonProtocol, w.framer), false);
    }
    await turn();
  }
  await done;
  const ms = performance.now() - t0;
  const cpu = process.cpuUsage(cpu0);
  return { path: name, ms, cpuMs: (cpu.user + cpu.system) / 1000, deliveries: total };
}

async function main(): Promise<void> {
  for (const [name, v] of [['BENCH_N', N], ['BENCH_MESSAGES', MESSAGES], ['BENCH_BURST', BURST], ['BENCH_REPS', REPS]] as const) {
    if (!Number.isInteger(v) || v <= 0) {
      console.error(`${name} must be a positive integer, got '${v}'.`);
      process.exit(2);
    }
  }
  const wss = new WebSocketServer({ port: 0, host: '127.0.0.1', perMessageDeflate: false, clientTracking: false });
  await new Promise<void>((resolve) => wss.once('listening', () => resolve()));
  const sockets: WebSocket[] = [];
  const tcp = new Map<WebSocket, Socket>();
  wss.on('connection', (ws, req) => {
    sockets.push(ws);
    tcp.set(ws, req.socket); // the upgraded socket, as the hub gets it from the 'upgrade' event
  });
  const child = fork(SELF, [], { execArgv: ['--import', 'tsx'], env: { ...process.env, WS_FRAMING_ROLE: 'receivers' }, cwd: ROOT });
  try {
    child.send({ type: 'connect', url: `ws://127.0.0.1:${(wss.address() as AddressInfo).port}`, n: N } satisfies ToChild);
    await waitFor(child, 'connected', `connecting ${N} receivers`);
    while (sockets.length < N) await turn();

    const writers: Record<PathName, Writer[]> = {
      'pre-encoded': sockets.map((ws) => new WebSocketTransport(ws, systemClock, { socket: tcp.get(ws) })),
      'ws.send': sockets.map((ws) => new WebSocketTransport(ws, systemClock, { preEncoded: false, socket: tcp.get(ws) })),
      'hand-framed': sockets.map((ws) => Object.assign(new CorkedWriter(ws), { framer: handFramer })),
      'ws.send, no cork': sockets.map((ws) => new WebSocketTransport(ws, systemClock, { preEncoded: false })),
    };
    if (writers['pre-encoded'].some((w) => w.framer === undefined)) throw new Error('the pre-encoded path is not available with this ws');

    const seq = { n: 0 };
    const rounds: Round[] = [];
    for (const name of PATHS) await round(child, name, writers[name], seq); // warm-up, not counted
    for (let rep = 0; rep < REPS; rep++) {
      for (const name of PATHS) rounds.push(await round(child, name, writers[name], seq));
    }

    const summary = PATHS.map((name) => {
      const mine = rounds.filter((r) => r.path === name);
      return {
        path: name,
        cpuUsPerDelivery: median(mine.map((r) => (r.cpuMs * 1000) / r.deliveries)),
        deliveriesPerSec: median(mine.map((r) => r.deliveries / (r.ms / 1000))),
        roundMs: median(mine.map((r) => r.ms)),
      };
    });
    const by = (name: PathName) => summary.find((s) => s.path === name)!;
    const base = by('ws.send');
    const fmt = (x: number, d = 2) => x.toFixed(d);
    const size = jsonProtocol.write({ type: MessageType.Invocation, target: 'Broadcast', arguments: [{ seq: 99999, t: 12345.678, pad: PAD }] }).length;
    console.log(`ws framing: ${N} receivers x ${MESSAGES} messages of ~${size} bytes per round, bursts of ${BURST} per turn, median of ${REPS} rounds`);
    console.log(`${'path'.padEnd(16)}  ${'server cpu us/delivery'.padStart(22)}  ${'deliveries/s'.padStart(12)}  ${'round ms'.padStart(8)}`);
    for (const s of summary) {
      console.log(`${s.path.padEnd(16)}  ${fmt(s.cpuUsPerDelivery).padStart(22)}  ${fmt(s.deliveriesPerSec, 0).padStart(12)}  ${fmt(s.roundMs, 0).padStart(8)}`);
    }
    console.log('\nagainst ws.send (the baseline): server CPU per delivery, and delivery rate');
    for (const s of summary.filter((x) => x.path !== 'ws.send')) {
      const gain = 1 - s.cpuUsPerDelivery / base.cpuUsPerDelivery;
      console.log(
        `  ${s.path.padEnd(16)} cpu x${fmt(s.cpuUsPerDelivery / base.cpuUsPerDelivery, 3)} (${gain >= 0 ? 'saves' : 'costs'} ${fmt(Math.abs(gain) * 100, 1)}%)  rate x${fmt(s.deliveriesPerSec / base.deliveriesPerSec, 3)}`,
      );
    }
    const out = path.join(ROOT, 'bench', 'results');
    mkdirSync(out, { recursive: true });
    writeFileSync(
      path.join(out, 'ws-framing.json'),
      JSON.stringify({ benchmark: 'ws-framing', date: new Date().toISOString(), node: process.version, n: N, messages: MESSAGES, burst: BURST, reps: REPS, summary, rounds }, null, 2) + '\n',
    );
    console.log('\nwrote bench/results/ws-framing.json');
  } finally {
    child.disconnect();
    for (const ws of sockets) ws.terminate();
    await new Promise<void>((resolve) => wss.close(() => resolve()));
  }
}

if (process.env.WS_FRAMING_ROLE === 'receivers') {
  void receivers();
} else {
  main().then(
    () => process.exit(0),
    (e: Error) => {
      console.error(e.stack ?? e.message);
      process.exit(1);
    },
  );
}
