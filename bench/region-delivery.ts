// The hub's delivery of states to region subscribers and to a whole-world compact subscriber, in one
// process with no sockets: CPU per state taken in by LocalFanout.publishStates (spatial index, whole-
// world frame, region marks) and its flushes (region frames), today's against the previous
// implementation (bench/lib/region-delivery-previous: pending Maps of state objects, frames encoded
// from the objects), measured in the same run.
//
//   node --import tsx bench/region-delivery.ts          (or: npm run bench -- region-delivery)
//   BENCH_AGENTS=10000 BENCH_BATCH=1000 BENCH_SUBSCRIBERS=20 BENCH_TICKS=20 BENCH_ROUNDS=7 to change the shape;
//   BENCH_PROFILE=today (or previous) runs only that one, under node --cpu-prof for instance
//
// The shape of bench/world-10k.ts: 10,000 agents hovering in 30 m circles over a 20 x 20 km world, from
// two senders at 10 Hz in batches of 1,000; 20 subscribers with encoding 'compact' and a box of a
// quarter of the world each (seeded places), one compact subscriber of the whole world. The hub
// context is a fake whose sends count states and bytes and settle at once; a ManualClock moves 10 ms
// between batches (the rate at which batches arrive at 100,000 states/s), so each batch is flushed
// before the next. Both implementations get the same state objects and must send the same number of
// states, or the run stops. Each round times BENCH_TICKS ticks of each, alternating; figures are
// medians of BENCH_ROUNDS rounds of process CPU time (user + system: the machine is shared). Each
// implementation also runs with no subscriber (the spatial index and publishStates alone): the
// difference, round by round, is the delivery's own cost, printed per state taken in and per state sent.
import { cpus, loadavg } from 'node:os';
import { StateFrameDecoder, type AgentState, type Region, type Subscription } from '@cam/protocol';
import { rng } from '@cam/testing';
import { CamMetrics } from '../apps/hub/src/metrics';
import { ManualClock } from '../apps/hub/src/signalr/clock';
import type { ClientProxy, HubContext, SendOptions } from '../apps/hub/src/signalr/types';
import { LocalFanout } from '../apps/hub/src/cam/local-fanout';
import { FLUSH_MS } from '../apps/hub/src/cam/region-delivery';
import { LocalFanout as PreviousLocalFanout } from './lib/region-delivery-previous/local-fanout';
import { median } from './lib/stats';

const AGENTS = Number(process.env.BENCH_AGENTS ?? 10_000);
const BATCH = Number(process.env.BENCH_BATCH ?? 1_000);
const SUBSCRIBERS = Number(process.env.BENCH_SUBSCRIBERS ?? 20);
const TICKS = Number(process.env.BENCH_TICKS ?? 20);
const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 7);
const SENDERS = 2;
const HALF = 10_000;

/** What the fake hub context was asked to send. */
interface Counts {
  messages: number;
  frameStates: number;
  jsonStates: number;
  bytes: number;
}

/** A HubContext whose sends count what they carry and settle at once. */
function countingHub(counts: Counts): HubContext {
  const frameStates = (payload: unknown): number => {
    const frame = (payload as { frame?: Uint8Array }).frame;
    if (!frame) return 0;
    counts.bytes += frame.byteLength;
    return new DataView(frame.buffer, frame.byteOffset, frame.byteLength).getUint32(4, true);
  };
  const count = (method: string, args: unknown[], receivers: number) => {
    counts.messages += receivers;
    if (method === 'AgentStateFrame') counts.frameStates += receivers * frameStates(args[0]);
    else if (method === 'AgentStateBatch') counts.jsonStates += receivers * (args[0] as { states: unknown[] }).states.length;
    else if (method === 'AgentState') counts.jsonStates += receivers;
  };
  const members = new Map<string, Set<string>>();
  const many = (ids: () => number): ClientProxy => ({ send: (method, args) => count(method, args, ids()) });
  return {
    clients: {
      all: many(() => 0),
      allExcept: () => many(() => 0),
      client: () => ({
        send: (method: string, args: unknown[], options?: SendOptions) => {
          count(method, args, 1);
          options?.settled?.(true);
        },
        invoke: async () => undefined,
      }),
      clients: (ids) => many(() => ids.length),
      group: (name) => many(() => members.get(name)?.size ?? 0),
      groups: () => many(() => 0),
      groupExcept: (name, ids) => many(() => [...(members.get(name) ?? [])].filter((id) => !ids.includes(id)).length),
      user: () => many(() => 0),
      users: () => many(() => 0),
    },
    groups: {
      add: async (connectionId, group) => void (members.get(group) ?? members.set(group, new Set()).get(group)!).add(connectionId),
      remove: async (connectionId, group) => void members.get(group)?.delete(connectionId),
    },
    connectionIds: () => [],
    abort: () => undefined,
  };
}

/** The region boxes of bench/world-10k.ts (seed 2026). */
function regions(): Region[] {
  const r = rng(2026);
  return Array.from({ length: SUBSCRIBERS }, () => {
    const x = -HALF + r() * HALF;
    const y = -HALF + r() * HALF;
    return { kind: 'box', min: [x, y, 0], max: [x + HALF, y + HALF, 600] };
  });
}

const homes = Array.from({ length: AGENTS }, (_, i) => {
  const r = rng(i + 1);
  return [(r() * 2 - 1) * (HALF - 100), (r() * 2 - 1) * (HALF - 100), 30 + r() * 400] as const;
});
const ids = homes.map((_, i) => `pub-${i % SENDERS}:agent-${i}`);

/** The states of one tick: per sender, its batches of BATCH states. */
function tick(seq: number): { sender: string; states: AgentState[] }[] {
  const bySender: { sender: string; states: AgentState[] }[][] = [];
  for (let p = 0; p < SENDERS; p++) {
    const mine: AgentState[] = [];
    for (let i = p; i < AGENTS; i += SENDERS) {
      const h = homes[i];
      const a = seq / 20 + i;
      mine.push({ id: ids[i], seq, t: seq / 10, position: [h[0] + Math.cos(a) * 30, h[1] + Math.sin(a) * 30, h[2]], velocity: [-Math.sin(a) * 1.5, Math.cos(a) * 1.5, 0], attitude: [0, 0, a], mode: 'hold', epoch: 1 });
    }
    const batches: { sender: string; states: AgentState[] }[] = [];
    for (let i = 0; i < mine.length; i += BATCH) batches.push({ sender: `pub-${p}`, states: mine.slice(i, i + BATCH) });
    bySender.push(batches);
  }
  // The senders' batches interleaved, as two publisher processes arrive at the hub.
  const out: { sender: string; states: AgentState[] }[] = [];
  for (let k = 0; bySender.some((b) => k < b.length); k++) for (const b of bySender) if (k < b.length) out.push(b[k]);
  return out;
}

interface Fanout {
  subscribe(connectionId: string, subscription: Subscription): void;
  publishStates(states: readonly AgentState[], sender: string): void;
}

interface Subject {
  name: string;
  fanout: Fanout;
  clock: ManualClock;
  counts: Counts;
}

/** A fan-out with the subscribers (or none: what the spatial index and publishStates cost alone). */
function subject(name: string, make: (hub: () => HubContext, metrics: CamMetrics, clock: ManualClock) => Fanout, subscribed = true): Subject {
  const counts: Counts = { messages: 0, frameStates: 0, jsonStates: 0, bytes: 0 };
  const hub = countingHub(counts);
  const clock = new ManualClock();
  const fanout = make(() => hub, new CamMetrics({ defaultMetrics: false }), clock);
  if (subscribed) {
    regions().forEach((region, k) => fanout.subscribe(`region-${k}`, { topics: ['AgentState'], encoding: 'compact', region }));
    fanout.subscribe('world', { topics: ['AgentState'], encoding: 'compact' });
  }
  return { name, fanout, clock, counts };
}

const makePrevious = (hub: () => HubContext, metrics: CamMetrics, clock: ManualClock) => new PreviousLocalFanout(hub, metrics, { clock });
const makeToday = (hub: () => HubContext, metrics: CamMetrics, clock: ManualClock) => new LocalFanout(hub, metrics, { clock });
const subjects = [subject('previous', makePrevious), subject('today', makeToday)];
const bare = [subject('previous', makePrevious, false), subject('today', makeToday, false)];
// BENCH_PROFILE=previous|today runs only that one, for a CPU profile (node --cpu-prof): no figures.
const PROFILE = process.env.BENCH_PROFILE;
if (PROFILE) {
  const s = subjects.find((x) => x.name === PROFILE);
  if (!s) throw new Error(`BENCH_PROFILE: ${PROFILE}: one of ${subjects.map((x) => x.name).join(', ')}`);
  const ticks = Array.from({ length: TICKS }, (_, k) => tick(k + 1));
  for (let round = 0; round < ROUNDS; round++) for (const batches of ticks) for (const { sender, states } of batches) (s.fanout.publishStates(states, sender), s.clock.advance(FLUSH_MS));
  process.exit(0);
}

// Ticks prepared before timing (the state objects are shared by both implementations).
const ticks = Array.from({ length: TICKS }, (_, k) => tick(k + 1));
const STATES_PER_ROUND = TICKS * AGENTS;

/** CPU ns per state taken in for TICKS ticks (each batch then FLUSH_MS of hub time); counts what was sent. */
function run(s: Subject): number {
  const c0 = process.cpuUsage();
  for (const batches of ticks) {
    for (const { sender, states } of batches) {
      s.fanout.publishStates(states, sender);
      s.clock.advance(FLUSH_MS);
    }
  }
  const c = process.cpuUsage(c0);
  return ((c.user + c.system) * 1000) / STATES_PER_ROUND;
}

// Warm-up (and a check that both send the same states).
for (const s of [...subjects, ...bare]) {
  run(s);
  run(s);
}
const [previous, today] = subjects;
if (previous.counts.frameStates !== today.counts.frameStates || previous.counts.messages !== today.counts.messages) {
  throw new Error(`the implementations sent different things: previous ${JSON.stringify(previous.counts)}, today ${JSON.stringify(today.counts)}`);
}
const perState = previous.counts.frameStates / (2 * STATES_PER_ROUND);

// One frame of today's region delivery, decoded: the states a subscriber gets are real.
function sampleFrame(): Uint8Array {
  let got: Uint8Array | undefined;
  const hub = countingHub({ messages: 0, frameStates: 0, jsonStates: 0, bytes: 0 });
  const client = hub.clients.client;
  hub.clients.client = (id) => ({ ...client(id), send: (method, args, options) => ((got ??= (args[0] as { frame: Uint8Array }).frame), options?.settled?.(true)) });
  const clock = new ManualClock();
  const f = new LocalFanout(() => hub, new CamMetrics({ defaultMetrics: false }), { clock });
  f.subscribe('one', { topics: ['AgentState'], encoding: 'compact', region: regions()[0] });
  for (const { sender, states } of ticks[0]) f.publishStates(states, sender);
  clock.advance(FLUSH_MS);
  return got!;
}
const check = new StateFrameDecoder();
if (check.decode(sampleFrame()) === 0) throw new Error('no region frame was sent');

const runs = new Map<Subject, number[]>([...subjects, ...bare].map((s) => [s, []]));
for (let round = 0; round < ROUNDS; round++) {
  // Alternate which goes first, so neither always runs after the other's garbage.
  const order = round % 2 === 0 ? [...subjects, ...bare] : [...subjects, ...bare].reverse();
  for (const s of order) runs.get(s)!.push(run(s));
}

console.log(`load average ${loadavg().map((l) => l.toFixed(1)).join(' ')} on ${cpus().length} cores (Node ${process.version})`);
console.log(
  `region delivery: ${AGENTS} agents from ${SENDERS} senders in batches of ${BATCH}, ${SUBSCRIBERS} quarter-world compact region subscribers + 1 whole-world compact subscriber; ` +
    `${perState.toFixed(2)} states sent per state taken in; medians of ${ROUNDS} rounds of ${TICKS} ticks (${STATES_PER_ROUND} states)`,
);
// Delivery = the run with the subscribers less the run without (index, publishStates), round by round.
const delivery = (k: number) => runs.get(subjects[k])!.map((ns, i) => ns - runs.get(bare[k])![i]);
const base = median(runs.get(subjects[0])!);
const baseDelivery = median(delivery(0));
console.log('  CPU per state taken in: all of publishStates and its flushes | with no subscriber | delivery (the difference) and per state sent');
subjects.forEach((s, k) => {
  const all = runs.get(s)!;
  const ns = median(all);
  const alone = median(runs.get(bare[k])!);
  const d = median(delivery(k));
  console.log(
    `  ${s.name.padEnd(9)} ${ns.toFixed(0).padStart(6)} ns (${Math.min(...all).toFixed(0)}..${Math.max(...all).toFixed(0)}) ${(base / ns).toFixed(2).padStart(5)}x less | ` +
      `${alone.toFixed(0).padStart(5)} ns | delivery ${d.toFixed(0).padStart(6)} ns, ${(d / perState).toFixed(1).padStart(5)} ns per state sent, ${(baseDelivery / d).toFixed(2).padStart(5)}x less than previous`,
  );
});
