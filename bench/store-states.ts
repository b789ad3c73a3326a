// The hub's per-state cost on the way in, without sockets or decoding: 10,000 agents at 10 Hz, held by
// two owner connections, published in batches of 1,000 through the rate quota and into the memory
// store (what PublishStates does after decoding), with a full-world snapshot built every 200 ms (the
// hub's default pacing under load: CAM_SNAPSHOT_INTERVAL_MS). The same states go through today's
// code (Quotas.stateRate taken by MemoryWorldStore.applyStates, as hub.ts does, + snapshotBuilder) and
// through the previous code (Quotas.admitStates then applyStates, bench/lib/store-states-previous.ts),
// interleaved round by round so both see the same machine load. The snapshot is built, not encoded
// (its encoding is the same work in both; the build decides which entries are encoded again).
//
//   npm run bench -- store-states
//   BENCH_ROUNDS=9 BENCH_TICKS=50 to change the shape
//
// Prints per variant the median CPU ns per state (process CPU, user + system, over a round: GC threads
// included), the median wall ns per state of the quota + store part and of the snapshot builds (their
// share per state), and previous / today (above 1: today is faster).
import { cpus, loadavg } from 'node:os';
import type { AgentAnnouncement, AgentState } from '@cam/protocol';
import { DEFAULT_WORLD } from '@cam/protocol';
import { rng } from '@cam/testing';
import { ManualClock } from '../apps/hub/src/signalr/clock';
import { MemoryWorldStore } from '../apps/hub/src/cam/memory-store';
import { DEFAULT_QUOTAS, Quotas } from '../apps/hub/src/cam/quotas';
import { snapshotBuilder } from '../apps/hub/src/cam/snapshots';
import type { AgentRecord, OwnerRef } from '../apps/hub/src/cam/store';
import { PreviousAgentStore, PreviousStateQuotas, previousSnapshotBuilder } from './lib/store-states-previous';
import { median } from './lib/stats';

const AGENTS = 10_000;
const BATCH = 1_000;
const HZ = 10;
const SNAPSHOT_MS = 200;
const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 7);
/** Ticks (1 / HZ s of hub time) per round. */
const TICKS = Number(process.env.BENCH_TICKS ?? 40);
/** Distinct state objects per agent, cycled (fresh objects per tick, as decoding makes, without allocating them in the timed loop). */
const GENERATIONS = 4;

const owners: OwnerRef[] = [
  { ownerId: 'worker-1', ownerKind: 'worker', connectionId: 'conn-1' },
  { ownerId: 'worker-2', ownerKind: 'worker', connectionId: 'conn-2' },
];
const ownerOfAgent = (i: number) => owners[i < AGENTS / 2 ? 0 : 1];
const idOf = (i: number) => `${ownerOfAgent(i).ownerId}:vtol-${i}`;

const r = rng(7);
/** generations[g][b]: the b-th batch of generation g (batches never mix owners). */
const generations: AgentState[][][] = [];
for (let g = 0; g < GENERATIONS; g++) {
  const batches: AgentState[][] = [];
  for (let start = 0; start < AGENTS; start += BATCH) {
    const batch: AgentState[] = [];
    for (let i = start; i < start + BATCH; i++) {
      batch.push({
        id: idOf(i),
        seq: g,
        t: g / HZ,
        position: [(r() * 2 - 1) * 20_000, (r() * 2 - 1) * 20_000, r() * 600],
        velocity: [(r() * 2 - 1) * 60, (r() * 2 - 1) * 60, r() * 4],
        attitude: [0, 0, r() * 6.28],
        mode: 'waypoint',
        epoch: 1,
      });
    }
    batches.push(batch);
  }
  generations.push(batches);
}

const announcementOf = (i: number): AgentAnnouncement => ({
  id: idOf(i),
  type: 'vtol',
  ownerId: ownerOfAgent(i).ownerId,
  ownerKind: 'worker',
  name: `VTOL ${i}`,
  state: generations[GENERATIONS - 1][Math.floor(i / BATCH)][i % BATCH],
});

interface Variant {
  readonly name: string;
  readonly clock: ManualClock;
  /** What PublishStates does with a decoded batch before the fan-out: the rate quota and the store; resolves to the states stored. */
  publish(states: readonly AgentState[], owner: OwnerRef): Promise<number>;
  build(): Promise<unknown>;
}

async function today(): Promise<Variant> {
  const clock = new ManualClock(1_000_000);
  const store = new MemoryWorldStore(DEFAULT_WORLD, clock);
  const quotas = new Quotas(DEFAULT_QUOTAS, clock, { quotaRefused() {} });
  for (let i = 0; i < AGENTS; i++) await store.claimAgent(announcementOf(i), ownerOfAgent(i));
  const build = snapshotBuilder(store, () => clock.now());
  return {
    name: 'today',
    clock,
    // The rate is taken by the store as it finds each agent (hub.ts publishStates).
    publish: async (states, owner) => {
      const rate = quotas.stateRate(owner.connectionId);
      const result = await store.applyStates(states, owner, rate);
      return rate.over.length === 0 ? result.accepted.length : -1;
    },
    build: () => build(),
  };
}

async function previous(): Promise<Variant> {
  const clock = new ManualClock(1_000_000);
  const now = () => clock.now();
  const store = new PreviousAgentStore(now);
  const quotas = new PreviousStateQuotas(DEFAULT_QUOTAS.statesPerAgentPerSecond, DEFAULT_QUOTAS.agentsPerServiceOwner, now);
  for (let i = 0; i < AGENTS; i++) {
    const owner = ownerOfAgent(i);
    const a = announcementOf(i);
    const record: AgentRecord = {
      announcement: { ...a, epoch: 1 },
      state: a.state,
      stateAt: now(),
      command: undefined,
      ownerId: owner.ownerId,
      ownerKind: owner.ownerKind,
      connectionId: owner.connectionId,
      epoch: 1,
    };
    store.put(record);
  }
  const build = previousSnapshotBuilder(store, now);
  return {
    name: 'previous',
    clock,
    publish: async (states, owner) => {
      const { admitted, over } = quotas.admitStates(owner.connectionId, states);
      const result = await store.applyStates(admitted, owner);
      return over.length === 0 ? result.accepted.length : -1;
    },
    build: async () => build(),
  };
}

interface Round {
  cpuNs: number;
  publishNs: number;
  buildNs: number;
}

let tickOf = 0;
async function round(v: Variant): Promise<Round> {
  let publishNs = 0;
  let buildNs = 0;
  let stored = 0;
  const c0 = process.cpuUsage();
  for (let tick = 0; tick < TICKS; tick++) {
    const batches = generations[tickOf++ % GENERATIONS];
    // Ten batches spread over the tick, as two publishers send them.
    for (let b = 0; b < batches.length; b++) {
      v.clock.advance(1000 / HZ / batches.length);
      const states = batches[b];
      const t0 = process.hrtime.bigint();
      stored += await v.publish(states, ownerOfAgent(b * BATCH));
      publishNs += Number(process.hrtime.bigint() - t0);
    }
    if ((tick * 1000) / HZ % SNAPSHOT_MS === 0) {
      const t0 = process.hrtime.bigint();
      await v.build();
      buildNs += Number(process.hrtime.bigint() - t0);
    }
  }
  const c = process.cpuUsage(c0);
  const states = TICKS * AGENTS;
  if (stored !== states) throw new Error(`${v.name}: stored ${stored} of ${states} states`);
  return { cpuNs: ((c.user + c.system) * 1000) / states, publishNs: publishNs / states, buildNs: buildNs / states };
}

const variants = [await previous(), await today()];
// Warm-up: both variants' code paths compiled before the timed rounds.
for (const v of variants) await round(v);
const results = new Map<string, Round[]>(variants.map((v) => [v.name, []]));
for (let i = 0; i < ROUNDS; i++) {
  for (const v of i % 2 === 0 ? variants : [...variants].reverse()) results.get(v.name)!.push(await round(v));
}

const med = (name: string, key: keyof Round) => median(results.get(name)!.map((x) => x[key]));
console.log(`store-states: ${AGENTS} agents at ${HZ} Hz in batches of ${BATCH}, snapshot every ${SNAPSHOT_MS} ms; ${ROUNDS} rounds of ${TICKS * AGENTS} states; node ${process.version}, ${cpus().length} cores, load ${loadavg().map((l) => l.toFixed(2)).join(' ')}`);
console.log('variant    cpu ns/state   quota + store   snapshot build   (medians; cpu: the process, every thread; parts: wall time per state)');
for (const v of variants) {
  const f = (key: keyof Round, width: number) => med(v.name, key).toFixed(1).padStart(width);
  console.log(`${v.name.padEnd(10)} ${f('cpuNs', 12)}  ${f('publishNs', 14)}  ${f('buildNs', 15)}`);
}
const ratio = (key: keyof Round) => (med('previous', key) / med('today', key)).toFixed(2);
console.log(`previous / today: cpu ${ratio('cpuNs')} x, quota + store ${ratio('publishNs')} x, snapshot build ${ratio('buildNs')} x`);
