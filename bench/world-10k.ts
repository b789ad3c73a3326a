// A world of 10,000 agents watched by 20 region subscribers with compact frames (plus one with the
// whole world) and one headless Chromium tab of the web app, next to today's JSON whole-world
// subscription in the same run.
//
//   node --import tsx bench/world-10k.ts          (or: npm run bench -- world-10k)
//   BENCH_SECONDS=5 BENCH_WARMUP=2 BENCH_AGENTS=10000 BENCH_SUBSCRIBERS=20 BENCH_BATCH=1000 to change the shape;
//   BENCH_VARIANTS=compact,burst,json (a comma list) picks variants; BENCH_TAB=0 leaves the tab out, BENCH_SKIP_BUILD=1 the
//   web build; BENCH_PUBLISHER=objects uses the first publishers (JSON objects on setInterval);
//   BENCH_HUB_NODE_OPTIONS=... gives the hub process NODE_OPTIONS (say --max-semi-space-size=8 to
//   compare another young generation with the 64 MB semi-spaces the hub runs with, as `npm start`);
//   BENCH_HUB_PROFILE=DIR writes the hub's CPU profile there; BENCH_TAB_PROFILE=FILE the tab's main-thread CPU
//   profile, BENCH_TAB_TRACE=FILE a Chromium trace of the tab's window (every thread's tasks: layout, GPU waits);
//   BENCH_TAB_QUERY=static=direct (say) opens the tab with more URL parameters of the app, for a baseline run;
//   BENCH_TAB_GPU=1 runs the tab's Chromium with GPU compositing on SwiftShader (as a browser with a GPU composites)
//   instead of the software compositing of --disable-gpu, which the e2e tests use: that one reads every WebGL
//   frame back on the tab's main thread.
//
// Two synthetic publisher processes (5,000 agents each, hovering in 30 m circles over a 20 x 20 km
// world: no vehicle model is flown, so the figures are the hub's and the subscribers', not the sim's)
// publish at 10 Hz in PublishStates batches of 1,000, one batch every 20 ms: as AgentHost publishes
// (each agent on its own phase of the 50 Hz steps). By default they speak MessagePack and rewrite
// pre-encoded batches in place on a fixed-rate schedule that catches up after a late turn (see
// lib/msgpack-publisher.ts), and hold a tick back while their socket has more than 2 MB queued
// (BENCH_MAX_QUEUED_MB) or while two ticks wait for the fence that confirms them (BENCH_TICKS_IN_FLIGHT,
// as @cam/client does), so a slow hub sees fresh states rather than a backlog; each reports what it handed to its socket, so "sent/offered" (publisher)
// and "hub took in/offered" (the hub's cam_messages_in_total) tell a slow publisher from a slow hub.
// Variant "compact regions": 20 subscribers (official client over MessagePack, encoding 'compact'),
// each with a 10 x 10 km box (a quarter of the world) at a seeded place, one compact subscriber of the
// whole world, and the tab (lib/world-tab.ts) with its camera-driven region. Variant "compact, whole
// ticks at once": the same without the tab, each publisher sending all its 5,000 agents at one instant
// every 100 ms (how publishers sent before AgentHost spread its agents' phases). Variant "JSON whole
// world" (today): 21 subscribers of AgentStateBatch for every agent, on bare SignalR JSON sockets that
// count states without parsing them (a lighter load generator than the compact subscribers, which
// decode every frame). Each variant has its own hub process, sampled through /proc for CPU and RSS.
// delivered/expected counts, per subscriber, the states received of agents inside its region against
// agents-inside x 10 Hz; latency is publish-to-receipt on one clock.
import { fork, spawnSync, type ChildProcess } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import WebSocket from 'ws';
import { CamClient } from '@cam/client';
import { FAR_RATE_HZ, PROTOCOL_VERSION, type AgentState, type Region } from '@cam/protocol';
import { regionFor } from '../apps/web/src/net/viewRegion';
import { rng } from '@cam/testing';
import { startHubProcess } from './lib/hub-process';
import { LightClient } from './lib/light-client';
import { MsgpackClient, StateBatchTemplate } from './lib/msgpack-publisher';
import { WorldTab, type TabFigures } from './lib/world-tab';
import { median, quantile } from './lib/stats';

const SELF = fileURLToPath(import.meta.url);
const SECONDS = Number(process.env.BENCH_SECONDS ?? 5);
const WARMUP = Number(process.env.BENCH_WARMUP ?? 2);
const AGENTS = Number(process.env.BENCH_AGENTS ?? 10_000);
const SUBSCRIBERS = Number(process.env.BENCH_SUBSCRIBERS ?? 20);
const PUBLISHERS = 2;
const BATCH = Number(process.env.BENCH_BATCH ?? 1000); // states per PublishStates message (the hub takes up to 5,000)
const HZ = 10;
const HALF = 10_000; // the world is [-HALF, HALF]^2 metres
const RS = '\u001e';
/** The headless Chromium tab (compact variant only; BENCH_TAB=0 leaves it out): its camera, so its region is about a quarter of the world. */
const TAB = process.env.BENCH_TAB !== '0';
const TAB_EYE: [number, number, number] = [2_000, 1_000, 1_000];
const TAB_TARGET: [number, number, number] = [2_000, 2_000, 100];
const now = () => performance.timeOrigin + performance.now();

type Control = { type: 'go' } | { type: 'measure' } | { type: 'report' } | { type: 'stop' };
/** `seconds`: the window the subscribers' process counted in, on its own clock (a busy process reads 'measure' late). */
interface SubReport { inside: number; expectedPerSecond: number; latencies: number[]; seconds: number }
/** What a publisher sent while measured: states/s handed to its socket, ticks/s, CPU (cores), bytes still queued. */
interface PubReport { statesPerSecond: number; ticksPerSecond: number; skipped: number; heldBack: number; cpu: number; bufferedMb: number }

/** Where agent i of publisher p hovers (deterministic, so subscribers know who is inside their region). */
function home(p: number, i: number): [number, number, number] {
  const r = rng(1_000 * p + i + 1);
  return [(r() * 2 - 1) * (HALF - 100), (r() * 2 - 1) * (HALF - 100), 30 + r() * 400];
}

function stateOf(id: string, h: [number, number, number], seq: number): AgentState {
  const a = seq / 20;
  return { id, seq, t: now() / 1000, position: [h[0] + Math.cos(a) * 30, h[1] + Math.sin(a) * 30, h[2]], velocity: [-Math.sin(a) * 1.5, Math.cos(a) * 1.5, 0], attitude: [0, 0, a], mode: 'hold' };
}

function regions(): Extract<Region, { kind: 'box' }>[] {
  const r = rng(2026);
  return Array.from({ length: SUBSCRIBERS }, () => {
    const x = -HALF + r() * HALF;
    const y = -HALF + r() * HALF;
    return { kind: 'box', min: [x, y, 0], max: [x + HALF, y + HALF, 600] };
  });
}

const inBox = (p: ArrayLike<number>, b: Extract<Region, { kind: 'box' }>, k = 0) =>
  p[k] >= b.min[0] && p[k] <= b.max[0] && p[k + 1] >= b.min[1] && p[k + 1] <= b.max[1] && p[k + 2] >= b.min[2] && p[k + 2] <= b.max[2];

// ---------------------------------------------------------------- child roles

let measuring = false;

/** Position, velocity and attitude of agent `h` at tick `seq` into out[0..8]: a 30 m circle at 1.5 m/s. */
function poseOf(h: [number, number, number], seq: number, out: Float64Array): void {
  const a = seq / 20;
  out[0] = h[0] + Math.cos(a) * 30;
  out[1] = h[1] + Math.sin(a) * 30;
  out[2] = h[2];
  out[3] = -Math.sin(a) * 1.5;
  out[4] = Math.cos(a) * 1.5;
  out[5] = 0;
  out[6] = 0;
  out[7] = 0;
  out[8] = a;
}

/**
 * How a synthetic publisher sends. 'prebuilt' (default): MessagePack, one PublishStates frame per
 * batch encoded once and rewritten in place each tick, on a fixed-rate schedule that catches up.
 * 'objects' (the first version, kept as the baseline): JSON, a new state object per agent per tick
 * through JSON.stringify, on setInterval (which drifts under load).
 */
const PUBLISHER = process.env.BENCH_PUBLISHER === 'objects' ? 'objects' : 'prebuilt';
/** Ticks sent back to back at most when the schedule is late; beyond that, ticks are skipped (and counted). */
const MAX_CATCH_UP = 3;
/**
 * A prebuilt publisher skips a tick while more than this many bytes wait in its socket (counted as
 * "held back"): states are state-like, so a newer tick replaces a queued one instead of queueing
 * behind it, as a real publisher should (BENCH_MAX_QUEUED_MB; 0 turns it off).
 */
const MAX_QUEUED_BYTES = Number(process.env.BENCH_MAX_QUEUED_MB ?? 2) * 1e6;
/**
 * Flow control as @cam/client does it: after each tick a publisher sends a fence (Time), which the
 * hub answers once it has taken in every batch before it; a tick is held back while this many ticks
 * are unconfirmed (BENCH_TICKS_IN_FLIGHT; 0 turns it off). A hub that falls behind then gets fresh
 * states a little less often, rather than a backlog in the kernel's socket buffers.
 */
const TICKS_IN_FLIGHT = Number(process.env.BENCH_TICKS_IN_FLIGHT ?? 2);
/**
 * Slices a prebuilt publisher cuts each 100 ms period into: slice j sends the batches b with
 * b % slices === j, one slice every period / slices. AgentHost publishes so (each agent at 10 Hz on
 * its own phase of the 50 Hz steps: a fifth of them every step), so 5 is the default; the variant
 * 'burst' sends every agent at one instant, as the publishers did before AgentHost spread them.
 */
const SLICES = 5;

interface PublisherLink {
  invoke(target: string, args: unknown[]): Promise<unknown>;
  /** Sends tick `seq` of the agents of slice `slice` (of the publisher's slices); returns the states sent. */
  tick(seq: number, slice: number): number;
  buffered(): number;
}

async function objectsLink(url: string, ids: string[], homes: [number, number, number][]): Promise<PublisherLink> {
  const c = await LightClient.connect(url.replace(/\/hub$/, ''));
  return {
    invoke: (target, args) => c.invoke(target, args),
    tick: (seq) => {
      for (let start = 0; start < ids.length; start += BATCH) {
        c.send('PublishStates', [{ states: ids.slice(start, start + BATCH).map((id, j) => stateOf(id, homes[start + j], seq)) }]);
      }
      return ids.length;
    },
    buffered: () => c.sendBuffered,
  };
}

async function prebuiltLink(url: string, ids: string[], homes: [number, number, number][], slices: number): Promise<PublisherLink> {
  const c = await MsgpackClient.connect(url);
  const batches: StateBatchTemplate[] = [];
  for (let start = 0; start < ids.length; start += BATCH) batches.push(new StateBatchTemplate(ids.slice(start, start + BATCH), 'hold'));
  const pose = new Float64Array(9);
  return {
    invoke: (target, args) => c.invoke(target, args),
    tick: (seq, slice) => {
      let sent = 0;
      for (let n = slice; n < batches.length; n += slices) {
        const b = batches[n];
        const t = now() / 1000;
        for (let i = 0, k = n * BATCH; i < b.count; i++, k++) {
          poseOf(homes[k], seq, pose);
          b.set(i, seq, t, pose);
        }
        c.sendFrame(b.bytes); // ws copies the bytes as it masks them, so the next tick may rewrite the template
        sent += b.count;
      }
      return sent;
    },
    buffered: () => c.sendBuffered,
  };
}

/** A synthetic publisher (agents hover on circles; no vehicle model): `count` agents at HZ. */
async function publisher(url: string, p: number, count: number, spread: number): Promise<void> {
  const ownerId = `world-pub-${p}`;
  const ids = Array.from({ length: count }, (_, i) => `w${p}-${i}`);
  const homes = ids.map((_, i) => home(p, i));
  const SPREAD = PUBLISHER === 'objects' ? 1 : spread;
  const c = await (PUBLISHER === 'objects' ? objectsLink(url, ids, homes) : prebuiltLink(url, ids, homes, SPREAD));
  await c.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'external' }]);
  for (let start = 0; start < count; start += 500) {
    await Promise.all(ids.slice(start, start + 500).map((id, j) => c.invoke('Announce', [{ id, type: 'vtol', ownerId, ownerKind: 'external', name: id, state: stateOf(id, homes[start + j], 0) }])));
  }
  // Traffic the hub sees while the subscribers set up: without it, the hub's client timeout closes us.
  setInterval(() => void c.invoke('Time', []).catch(() => undefined), 5_000).unref();
  const period = 1000 / (HZ * SPREAD);
  let step = 0; // slices sent or skipped; the agents' seq counts whole periods
  let timer: NodeJS.Timeout | undefined;
  const sent = { states: 0, ticks: 0, skipped: 0, heldBack: 0, cpu0: process.cpuUsage(), t0: 0 };
  let inFlight = 0;
  const send = () => {
    const slice = step % SPREAD;
    const seq = Math.floor(step++ / SPREAD) + 1;
    if ((TICKS_IN_FLIGHT > 0 && inFlight >= TICKS_IN_FLIGHT * SPREAD) || (PUBLISHER === 'prebuilt' && MAX_QUEUED_BYTES > 0 && c.buffered() > MAX_QUEUED_BYTES)) {
      sent.heldBack++;
      return;
    }
    sent.ticks += 1 / SPREAD;
    sent.states += c.tick(seq, slice);
    if (TICKS_IN_FLIGHT > 0) {
      inFlight++;
      const confirmed = () => void inFlight--;
      c.invoke('Time', []).then(confirmed, confirmed);
    }
  };
  // Fixed rate: tick k is due at start + k * period; a late turn sends the ticks it owes (up to MAX_CATCH_UP).
  let start = 0;
  let due = 0;
  const fixedRate = () => {
    const owed = Math.floor((performance.now() - start) / period) + 1;
    let n = 0;
    while (due < owed && n++ < MAX_CATCH_UP) {
      due++;
      send();
    }
    if (due < owed) {
      sent.skipped += owed - due;
      step += owed - due;
      due = owed;
    }
    timer = setTimeout(fixedRate, Math.max(0, start + due * period - performance.now()));
  };
  process.on('message', (m: Control) => {
    if (m.type === 'go' && !timer) {
      if (PUBLISHER === 'objects') timer = setInterval(send, period);
      else {
        start = performance.now();
        fixedRate();
      }
    }
    if (m.type === 'measure') Object.assign(sent, { states: 0, ticks: 0, skipped: 0, heldBack: 0, cpu0: process.cpuUsage(), t0: performance.now() });
    if (m.type === 'report') {
      const cpu = process.cpuUsage(sent.cpu0);
      const seconds = (performance.now() - sent.t0) / 1000;
      process.send!({ type: 'report', pub: { statesPerSecond: sent.states / seconds, ticksPerSecond: sent.ticks / seconds, skipped: sent.skipped, heldBack: sent.heldBack, cpu: (cpu.user + cpu.system) / 1e6 / seconds, bufferedMb: c.buffered() / 1e6 } });
    }
    if (m.type === 'stop') {
      clearInterval(timer);
      clearTimeout(timer);
      timer = undefined;
    }
  });
  process.send!({ type: 'ready' });
}

class Recorder {
  inside = 0;
  latencies: number[] = [];
  constructor(readonly expectedPerSecond: number) {}
  sample(at: number, t: number): void {
    // Every 7th state keeps the arrays small; the quantiles do not need all of them.
    if (this.inside % 7 === 0) this.latencies.push(at - t * 1000);
  }
}

function answer(recorders: Recorder[]): void {
  let from = 0;
  process.on('message', (m: Control) => {
    if (m.type === 'measure') {
      measuring = true;
      from = performance.now();
      for (const r of recorders) {
        r.inside = 0;
        r.latencies = [];
      }
    }
    if (m.type === 'report') {
      measuring = false;
      const seconds = (performance.now() - from) / 1000;
      process.send!({ type: 'report', subs: recorders.map((r) => ({ inside: r.inside, expectedPerSecond: r.expectedPerSecond, latencies: r.latencies, seconds })) });
    }
  });
}

function expectedInside(box: Extract<Region, { kind: 'box' }> | undefined): number {
  let n = 0;
  for (let p = 0; p < PUBLISHERS; p++) for (let i = 0; i < AGENTS / PUBLISHERS; i++) if (!box || inBox(home(p, i), box)) n++;
  return n * HZ;
}

/** The official client over MessagePack; a loaded machine may refuse a negotiate now and then. */
async function connectRetrying(url: string, ownerId: string): Promise<CamClient> {
  for (let attempt = 1; ; attempt++) {
    try {
      return await CamClient.connect({ url, ownerId, ownerKind: 'external', protocol: 'messagepack', logLevel: 'none' });
    } catch (error) {
      if (attempt >= 5) throw error;
      await new Promise((r) => setTimeout(r, 1_000 * attempt));
    }
  }
}

async function compactSubscribers(url: string): Promise<void> {
  const boxes: (Extract<Region, { kind: 'box' }> | undefined)[] = [...regions(), undefined];
  const recorders: Recorder[] = [];
  for (const [k, box] of boxes.entries()) {
    const client = await connectRetrying(url, `world-sub-${k}`);
    const rec = new Recorder(expectedInside(box));
    recorders.push(rec);
    client.onStateFrame((f) => {
      if (!measuring) return;
      const at = now();
      for (let i = 0; i < f.count; i++) {
        // Margin states (a cell beyond the box) are delivered but not counted against expected.
        if (box && !inBox(f.position, box, 3 * i)) continue;
        rec.inside++;
        rec.sample(at, f.t[i]);
      }
    });
    await client.subscribe({ topics: ['AgentAnnouncement', 'AgentState'], encoding: 'compact', ...(box ? { region: box } : {}) });
  }
  answer(recorders);
  process.send!({ type: 'ready' });
}

async function jsonSubscribers(url: string): Promise<void> {
  const recorders: Recorder[] = [];
  for (let k = 0; k <= SUBSCRIBERS; k++) {
    const res = await fetch(`${url}/negotiate?negotiateVersion=1`, { method: 'POST' });
    const { connectionToken } = (await res.json()) as { connectionToken: string };
    const ws = new WebSocket(`${url.replace(/^http/, 'ws')}?id=${connectionToken}`, { perMessageDeflate: false });
    await new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject));
    const rec = new Recorder(expectedInside(undefined));
    recorders.push(rec);
    let buffer = '';
    let answered = 0;
    ws.on('message', (data) => {
      buffer += data.toString();
      let end: number;
      let start = 0;
      while ((end = buffer.indexOf(RS, start)) >= 0) {
        const record = buffer.slice(start, end);
        start = end + 1;
        if (!record.startsWith('{"type":1,"target":"AgentStateBatch')) {
          if (record.startsWith('{"type":3')) answered++;
          continue;
        }
        if (!measuring) continue;
        // Count without parsing (as bench/hub-states.ts): the hub is measured, not this process.
        const at = now();
        const tAt = record.indexOf('"t":');
        const t = Number.parseFloat(record.slice(tAt + 4, tAt + 40));
        for (let i = record.indexOf('"seq":'); i >= 0; i = record.indexOf('"seq":', i + 6)) {
          rec.inside++;
          rec.sample(at, t);
        }
      }
      buffer = buffer.slice(start);
    });
    ws.send(JSON.stringify({ protocol: 'json', version: 1 }) + RS);
    ws.send(JSON.stringify({ type: 1, invocationId: '1', target: 'Hello', arguments: [{ protocolVersion: PROTOCOL_VERSION, ownerId: `world-json-${k}`, ownerKind: 'external' }] }) + RS);
    ws.send(JSON.stringify({ type: 1, invocationId: '2', target: 'Subscribe', arguments: [{ topics: ['AgentState'], batched: true }] }) + RS);
    const deadline = Date.now() + 30_000;
    while (answered < 2 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 20));
    setInterval(() => ws.send(JSON.stringify({ type: 6 }) + RS), 5_000).unref();
  }
  answer(recorders);
  process.send!({ type: 'ready' });
}

// ---------------------------------------------------------------- orchestration

function forkRole(args: string[]): Promise<ChildProcess> {
  const child = fork(SELF, args, { execArgv: ['--import', 'tsx'], stdio: ['ignore', 'inherit', 'inherit', 'ipc'] });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${args.join(' ')} not ready within 120 s`)), 120_000);
    child.on('message', (m: { type: string }) => {
      if (m.type !== 'ready') return;
      clearTimeout(timer);
      resolve(child);
    });
    child.once('exit', (code) => code !== 0 && code !== null && reject(new Error(`${args.join(' ')} exited with ${code}`)));
  });
}

function cpuMs(pid: number): number {
  const stat = readFileSync(`/proc/${pid}/stat`, 'utf8');
  const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
  return (Number(f[11]) + Number(f[12])) * 10;
}

function report<K extends 'subs' | 'pub'>(child: ChildProcess, key: K): Promise<{ subs: SubReport[]; pub: PubReport }[K]> {
  return new Promise((resolve) => {
    child.on('message', (m: { type: string; subs?: SubReport[]; pub?: PubReport }) => m.type === 'report' && resolve(m[key] as { subs: SubReport[]; pub: PubReport }[K]));
    child.send({ type: 'report' } satisfies Control);
  });
}

/** One counter of the hub's /metrics (summed over label sets matching `labels`). */
async function metric(hubUrl: string, name: string, labels = ''): Promise<number> {
  const text = await (await fetch(`${hubUrl}/metrics`)).text();
  let sum = 0;
  for (const line of text.split('\n')) if (line.startsWith(name) && line.includes(labels)) sum += Number(line.slice(line.lastIndexOf(' ') + 1));
  return sum;
}

interface Outcome {
  tab: TabFigures | undefined;
  pubs: PubReport[];
  publishedRatio: number;
  closed: number;
  /** Whole-world frames replaced in a slow subscriber's queue by a newer one of the same batch (cam_queue_drops_total coalesced), per second measured. */
  coalescedPerSecond: number;
  name: string;
  ratios: number[];
  p50: number;
  p99: number;
  hubCpu: number;
  /** CPU (cores) of the subscribers' process (all of them decode in one) in the measured window. */
  subsCpu: number;
  rssMb: number;
  deliveredPerSec: number;
  /** The subscribers' counting window and the lead's, in seconds. */
  windows: [number, number];
}

async function variant(name: string, role: string, slices: number, withTab = false): Promise<Outcome> {
  const hub = await startHubProcess({ CAM_MAX_AGENTS_PER_OWNER: String(AGENTS), ...(process.env.BENCH_HUB_NODE_OPTIONS ? { NODE_OPTIONS: process.env.BENCH_HUB_NODE_OPTIONS } : {}) });
  const url = `${hub.url}/hub`;
  const children: ChildProcess[] = [];
  let tab: WorldTab | undefined;
  try {
    const pubs = await Promise.all(Array.from({ length: PUBLISHERS }, (_, p) => forkRole(['publisher', url, String(p), String(AGENTS / PUBLISHERS), String(slices)])));
    children.push(...pubs);
    const subs = await forkRole([role, url]);
    children.push(subs);
    // The tab loads before the states flow: a hub busy with 100,000 states/s serves its files slowly.
    if (withTab && TAB) tab = await WorldTab.open(hub.url, TAB_EYE, TAB_TARGET);
    for (const p of pubs) p.send({ type: 'go' } satisfies Control);
    await new Promise((r) => setTimeout(r, WARMUP * 1000));
    const in0 = await metric(hub.url, 'cam_messages_in_total', 'topic="AgentState"');
    const coalesced0 = await metric(hub.url, 'cam_queue_drops_total', 'kind="coalesced"');
    const cpu0 = cpuMs(hub.pid);
    const subsCpu0 = cpuMs(subs.pid!);
    const t0 = Date.now();
    for (const c of [subs, ...pubs]) c.send({ type: 'measure' } satisfies Control);
    // Settled at once, so that a failure surfaces after the wait below, not as an unhandled rejection.
    const tabFigures = tab?.measure(SECONDS * 1000).then((figures) => ({ figures }), (error: unknown) => ({ error }));
    await new Promise((r) => setTimeout(r, SECONDS * 1000));
    const tabOutcome = await tabFigures;
    if (tabOutcome && 'error' in tabOutcome) throw tabOutcome.error;
    const tabResult = tabOutcome?.figures;
    const [got, ...pubReports] = await Promise.all([report(subs, 'subs'), ...pubs.map((p) => report(p, 'pub'))]);
    const elapsed = (Date.now() - t0) / 1000;
    const hubCpu = (cpuMs(hub.pid) - cpu0) / (elapsed * 1000);
    const subsCpu = (cpuMs(subs.pid!) - subsCpu0) / (elapsed * 1000);
    const rssMb = hub.rssMb();
    const publishedRatio = (await metric(hub.url, 'cam_messages_in_total', 'topic="AgentState"') - in0) / elapsed / (AGENTS * HZ);
    const closed = await metric(hub.url, 'cam_quota_refusals_total', 'maxQueuedBytes');
    const coalescedPerSecond = ((await metric(hub.url, 'cam_queue_drops_total', 'kind="coalesced"')) - coalesced0) / elapsed;
    // The tab's baseline (full models) after the window: it takes the cores the hub and the subscribers measured above had.
    if (tab && tabResult) tabResult.baseline = await tab.measureBaseline(SECONDS * 1000);
    for (const p of pubs) p.send({ type: 'stop' } satisfies Control);
    const all = got.flatMap((s) => s.latencies).sort((a, b) => a - b);
    return {
      name,
      tab: tabResult,
      pubs: pubReports,
      publishedRatio,
      closed,
      coalescedPerSecond,
      ratios: got.map((s) => s.inside / s.seconds / s.expectedPerSecond),
      p50: quantile(all, 0.5),
      p99: quantile(all, 0.99),
      hubCpu,
      subsCpu,
      rssMb,
      deliveredPerSec: got.reduce((n, s) => n + s.inside / s.seconds, 0),
      windows: [got[0]?.seconds ?? 0, elapsed],
    };
  } catch (error) {
    if (!hub.alive()) console.error(`the hub process ended: ${hub.ready.child.exitCode ?? hub.ready.child.signalCode}`);
    throw error;
  } finally {
    await tab?.close();
    for (const c of children) c.kill('SIGTERM');
    await hub.stop();
  }
}

/** What the tab's camera region promises, about (the hub rounds to grid cells): states/s inside its circle, full rate near the focus, 1 Hz beyond. */
function tabPromise(): { near: number; far: number; perSecond: number } {
  const region = regionFor({ x: TAB_TARGET[0], y: TAB_TARGET[1], z: TAB_TARGET[2] }, { x: TAB_EYE[0], y: TAB_EYE[1], z: TAB_EYE[2] });
  if (region.kind !== 'circle') throw new Error('the tab region is a circle');
  let near = 0;
  let far = 0;
  for (let p = 0; p < PUBLISHERS; p++) {
    for (let i = 0; i < AGENTS / PUBLISHERS; i++) {
      const h = home(p, i);
      if (Math.hypot(h[0] - region.center[0], h[1] - region.center[1]) > region.radius) continue;
      const f = region.focus ?? [region.center[0], region.center[1], 0];
      if (Math.hypot(h[0] - f[0], h[1] - f[1], h[2] - f[2]) <= (region.fullRateWithin ?? Infinity)) near++;
      else far++;
    }
  }
  return { near, far, perSecond: near * HZ + far * FAR_RATE_HZ };
}

function printTab(t: TabFigures): void {
  const promise = tabPromise();
  console.log(
    `  headless Chromium tab (camera region ${promise.near} agents near + ${promise.far} far, about ${promise.perSecond.toLocaleString('en-US')} states/s promised): ` +
      `${Math.round(t.statesPerSecond).toLocaleString('en-US')} states/s in ${t.framesPerSecond.toFixed(0)} frames/s (${(t.statesPerSecond / promise.perSecond).toFixed(2)} of promised, margin cells included); ${t.agentsDrawn} agents drawn, ${t.agentsLive} of them live`,
  );
  // The tab as it runs (level of detail on), then the same tab with every live agent drawn with its full model (lib/world-tab.ts).
  for (const f of [t, t.baseline]) {
    if (!f) continue;
    console.log(
      `    ${f.lod ? 'level of detail on ' : 'full models (lod off)'}: ${f.agentsFull} full models; drawn frames ${f.fps.toFixed(1)} fps (${f.frames}), interval p50 ${f.drawnP50Ms.toFixed(1)} ms p99 ${f.drawnP99Ms.toFixed(1)} ms; animation frame interval p50 ${f.frameP50Ms.toFixed(1)} ms p99 ${f.frameP99Ms.toFixed(1)} ms; ` +
        `publish-to-draw p50 ${f.drawAgeP50Ms.toFixed(1)} ms p99 ${f.drawAgeP99Ms.toFixed(1)} ms (${f.drawAgeStates.toLocaleString('en-US')} states; at receipt p50 ${f.receiptAgeP50Ms.toFixed(1)} ms p99 ${f.receiptAgeP99Ms.toFixed(1)} ms); ` +
        `scene update median ${f.updateMedianMs.toFixed(2)} ms p95 ${f.updateP95Ms.toFixed(2)} ms; render call median ${f.renderMedianMs.toFixed(2)} ms`,
    );
    console.log(
      `      main thread on hub messages ${f.messageMsPerSecond.toFixed(1)} ms/s: decoding (SignalR parse + frame decode) ${f.decodeMsPerSecond.toFixed(1)} ms/s = ${f.decodeNsPerState.toFixed(0)} ns/state, ` +
        `store update ${f.applyMsPerSecond.toFixed(1)} ms/s; longest message ${f.longestMessageMs.toFixed(1)} ms (since the page loaded ${f.longestMessageSinceLoadMs.toFixed(1)} ms)`,
    );
  }
  if (t.baseline) {
    const b = t.baseline;
    console.log(
      `    ratio full models / level of detail: drawn frame interval p50 ${(b.drawnP50Ms / t.drawnP50Ms).toFixed(2)}x, p99 ${(b.drawnP99Ms / t.drawnP99Ms).toFixed(2)}x; ` +
        `animation frame interval p99 ${(b.frameP99Ms / t.frameP99Ms).toFixed(2)}x; fps ${(t.fps / b.fps).toFixed(2)}x in favour of level of detail`,
    );
  }
}

async function main(): Promise<void> {
  const [role, ...args] = process.argv.slice(2);
  // A child role ends with the run that forked it, even when that run crashed.
  if (role) process.on('disconnect', () => process.exit(0));
  if (role === 'publisher') return publisher(args[0], Number(args[1]), Number(args[2]), Number(args[3]));
  if (role === 'compact') return compactSubscribers(args[0]);
  if (role === 'json') return jsonSubscribers(args[0]);
  console.log(`load average ${loadavg().map((l) => l.toFixed(1)).join(' ')} on ${cpus().length} cores`);
  console.log(`world-10k: ${AGENTS} agents by ${PUBLISHERS} publishers at ${HZ} Hz; ${SUBSCRIBERS} region subscribers + 1 whole world; ${WARMUP} s warm-up, ${SECONDS} s measured`);
  if (TAB && process.env.BENCH_SKIP_BUILD !== '1') {
    // The tab loads the built web app from the hub (BENCH_SKIP_BUILD=1 when apps/web/dist is current).
    const build = spawnSync('npm', ['run', 'build', '-w', '@cam/web'], { cwd: fileURLToPath(new URL('..', import.meta.url)), stdio: 'ignore' });
    if (build.status !== 0) throw new Error('building the web app failed (npm run build)');
  }
  // BENCH_VARIANTS: a comma list of 'compact', 'burst' and 'json' (for quick checks); all three by default.
  const only = new Set((process.env.BENCH_VARIANTS ?? 'compact,burst,json').split(','));
  const results: Outcome[] = [];
  if (only.has('compact')) results.push(await variant('compact regions (MessagePack)', 'compact', SLICES, true));
  if (only.has('burst')) results.push(await variant('compact, whole ticks at once', 'compact', 1));
  if (only.has('json')) results.push(await variant('JSON whole world (today)', 'json', SLICES));
  const base = results[results.length - 1];
  console.log('results (delivered/expected per subscriber, the last one the whole world; latency publish-to-receipt on one clock):');
  for (const r of results) {
    console.log(
      `  ${r.name.padEnd(30)} [${r.ratios.map((x) => x.toFixed(2)).join(" ")}] delivered/expected median ${median(r.ratios).toFixed(3)} (min ${Math.min(...r.ratios).toFixed(3)})  ` +
        `${Math.round(r.deliveredPerSec).toLocaleString('en-US')} states/s  p50 ${r.p50.toFixed(1)} ms  p99 ${r.p99.toFixed(1)} ms  ` +
        `hub CPU ${(r.hubCpu * 100).toFixed(0)}% (${(r.hubCpu / base.hubCpu).toFixed(2)}x)  RSS ${r.rssMb.toFixed(0)} MB  ` +
        `hub took in/offered ${r.publishedRatio.toFixed(2)}  hub CPU per state taken in ${((r.hubCpu * 1e6) / (r.publishedRatio * AGENTS * HZ)).toFixed(1)} us  subscribers closed for queued bytes ${r.closed}  messages coalesced away ${r.coalescedPerSecond.toFixed(1)}/s`,
    );
    console.log(
      `  ${''.padEnd(30)} publishers sent/offered ${r.pubs.map((p) => (p.statesPerSecond / ((AGENTS / PUBLISHERS) * HZ)).toFixed(2)).join(' ')}  ` +
        `ticks/s ${r.pubs.map((p) => p.ticksPerSecond.toFixed(1)).join(' ')} (skipped late ${r.pubs.map((p) => p.skipped).join(' ')}, held back (hub behind) ${r.pubs.map((p) => p.heldBack).join(' ')})  CPU ${r.pubs.map((p) => `${(p.cpu * 100).toFixed(0)}%`).join(' ')}  ` +
        `left in socket ${r.pubs.map((p) => `${p.bufferedMb.toFixed(1)} MB`).join(' ')}  subscribers' process CPU ${(r.subsCpu * 100).toFixed(0)}%, counted for ${r.windows[0].toFixed(2)} s of the ${r.windows[1].toFixed(2)} s measured`,
    );
    if (r.tab) printTab(r.tab);
  }
}

main().catch((error) => {
  console.error(error);
  process.exit(1);
});
