// Seeded fuzz of the hand-over on the in-memory pair: tabs and workers connect, close cleanly, drop,
// come back, publish, while the clock jumps. After every step the registry must hold every agent
// (nothing is lost), each exactly where the rules put it. A failing seed prints its steps; pin it
// below as a named regression test.
import { afterEach, describe, expect, it } from 'vitest';
import { PROTOCOL_VERSION, type AgentState } from '@cam/protocol';
import { CamTestHub, announcement, state, type CamTestClient } from './support/cam-hub';

const GRACE = 3_000;
const RETRY = 1_000;
const TABS = ['tab-0', 'tab-1', 'tab-2'];
const WORKERS = ['worker-0', 'worker-1'];

/** mulberry32: a small seeded generator, so a seed replays exactly. */
function random(seed: number): () => number {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

interface Live {
  client: CamTestClient;
  capacity?: number;
}

let hub: CamTestHub | undefined;
afterEach(async () => {
  await hub?.close();
  hub = undefined;
});

async function run(seed: number, steps: number): Promise<void> {
  const rnd = random(seed);
  const pick = <T>(list: readonly T[]): T => list[Math.floor(rnd() * list.length)];
  hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
  const h = hub;
  // Links are delivered in a seeded order each round, so racing ends and Hellos interleave both ways.
  h.net.shuffle = random(seed ^ 0x5eed);
  const live = new Map<string, Live>();
  /** connectionId -> clock time of an abrupt loss of a tab (its agents wait out the grace). */
  const dropped = new Map<string, number>();
  const announced = new Set<string>();
  const epochs = new Map<string, number>();
  const log: string[] = [];
  let nextAgent = 0;

  async function check(step: number): Promise<void> {
    const fail = (what: string) => {
      throw new Error(`seed ${seed}, step ${step}: ${what}\n  steps:\n  ${log.join('\n  ')}`);
    };
    const { agents } = await h.cam.store.contents();
    const ids = new Set(agents.map((a) => a.announcement.id));
    for (const id of announced) if (!ids.has(id)) fail(`agent ${id} was lost`);
    const liveConnections = new Map([...live.values()].map((l) => [l.client.connectionId, l]));
    const held = new Set(h.handover!.heldAgents());
    const load = new Map<string, number>();
    for (const record of agents) {
      const id = record.announcement.id;
      if (record.announcement.epoch !== record.epoch) fail(`${id}: announcement epoch ${record.announcement.epoch} != record epoch ${record.epoch}`);
      if (record.epoch < (epochs.get(id) ?? 0)) fail(`${id}: epoch went down to ${record.epoch}`);
      epochs.set(id, record.epoch);
      load.set(record.connectionId, (load.get(record.connectionId) ?? 0) + 1);
      if (liveConnections.has(record.connectionId)) continue;
      const lostAt = dropped.get(record.connectionId);
      const inGrace = lostAt !== undefined && h.clock.now() < lostAt + GRACE;
      if (!held.has(id) && !inGrace) fail(`${id} sits on dead connection ${record.connectionId} (${record.ownerId}), neither held nor in its grace period`);
    }
    for (const l of live.values()) {
      if (l.capacity !== undefined && (load.get(l.client.connectionId) ?? 0) > l.capacity) {
        fail(`${l.client.ownerId} holds ${load.get(l.client.connectionId)} agents, past its capacity ${l.capacity}`);
      }
    }
    if (held.size > 0) {
      for (const l of live.values()) {
        if (l.capacity !== undefined && (load.get(l.client.connectionId) ?? 0) < l.capacity) {
          fail(`${held.size} agents held while ${l.client.ownerId} has room`);
        }
      }
    }
    // A tab that is back has its agents: none of them on a worker or held.
    for (const record of agents) {
      const home = h.handover!.homeOf(record.announcement.id) ?? record.ownerId;
      const tabBack = live.get(home);
      if (tabBack && record.connectionId !== tabBack.client.connectionId && (record.ownerKind === 'worker' || held.has(record.announcement.id))) {
        fail(`${record.announcement.id} of ${home} is on ${record.ownerId} though ${home} is back`);
      }
    }
  }

  for (let step = 0; step < steps; step++) {
    const roll = rnd();
    if (roll < 0.25) {
      const ownerId = pick(TABS);
      if (!live.has(ownerId)) {
        const client = await h.connect(ownerId);
        live.set(ownerId, { client });
        const count = Math.floor(rnd() * 3);
        const ids = Array.from({ length: count }, () => `a${nextAgent++}`);
        log.push(`${ownerId} connects (${client.connectionId.slice(0, 4)}) and announces [${ids.join(' ')}]`);
        for (const id of ids) {
          await client.call('Announce', announcement(id, ownerId));
          announced.add(id);
        }
      }
    } else if (roll < 0.4) {
      const ownerId = pick(WORKERS);
      if (!live.has(ownerId)) {
        // Sometimes a tab's end is still in flight and reaches the hub in the same round as the worker.
        const racing = rnd() < 0.3 ? [...live.entries()].find(([, l]) => l.capacity === undefined) : undefined;
        if (racing) {
          live.delete(racing[0]);
          if (rnd() < 0.5) racing[1].client.close();
          else {
            dropped.set(racing[1].client.connectionId, h.clock.now());
            racing[1].client.drop();
          }
        }
        const capacity = 1 + Math.floor(rnd() * 3);
        const client = await h.connect(ownerId, 'worker', { capacity, hello: false });
        // The tab's end (if any) and this Hello reach the hub in the same round, in a seeded order.
        const ownerToken = h.ownerTokens.get(ownerId);
        const welcome = await client.call('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'worker', capacity, ...(ownerToken ? { ownerToken } : {}) });
        h.ownerTokens.set(ownerId, welcome.ownerToken);
        live.set(ownerId, { client, capacity });
        log.push(`${racing ? `${racing[0]} ends as ` : ''}${ownerId} connects with capacity ${capacity}`);
      }
    } else if (roll < 0.6) {
      const ownerId = pick([...TABS, ...WORKERS]);
      const l = live.get(ownerId);
      if (l) {
        live.delete(ownerId);
        if (rnd() < 0.5) {
          log.push(`${ownerId} closes`);
          l.client.close();
        } else {
          log.push(`${ownerId} drops at ${h.clock.now()}`);
          if (l.capacity === undefined) dropped.set(l.client.connectionId, h.clock.now());
          l.client.drop();
        }
        await h.settle();
      }
    } else if (roll < 0.7) {
      // A tab reopens: the new connection says Hello (and may announce an agent of its owner again)
      // while the old one is still up; then the old one closes or drops.
      const ownerId = pick(TABS);
      const old = live.get(ownerId);
      if (old) {
        const client = await h.connect(ownerId);
        live.set(ownerId, { client });
        const again = [...announced].filter(() => rnd() < 0.3).slice(0, 1);
        for (const id of again) await client.call('Announce', announcement(id, ownerId)).catch(() => {});
        const clean = rnd() < 0.5;
        log.push(`${ownerId} reopens (${client.connectionId.slice(0, 4)}), re-announces [${again.join(' ')}], old ${clean ? 'closes' : 'drops'} at ${h.clock.now()}`);
        if (clean) old.client.close();
        else {
          dropped.set(old.client.connectionId, h.clock.now());
          old.client.drop();
        }
        await h.settle();
      }
    } else if (roll < 0.85) {
      const ms = Math.floor(rnd() * 2 * GRACE);
      log.push(`clock + ${ms}`);
      await h.advance(ms);
    } else {
      // Every live owner publishes its agents' states under the epoch the registry gave them.
      for (const l of live.values()) {
        const mine = await h.cam.store.agentsOfConnection(l.client.connectionId);
        if (mine.length === 0) continue;
        const states: AgentState[] = mine.map((r) => state(r.announcement.id, r.state.seq + 1, { epoch: r.epoch }));
        await l.client.call('PublishStates', { states });
      }
      log.push('owners publish');
    }
    await check(step);
  }
}

// CAM_FUZZ_SEEDS=500 explores further (500 seeds of 120 steps passed when this was written).
const SEEDS = Number(process.env.CAM_FUZZ_SEEDS ?? 20);
const STEPS = process.env.CAM_FUZZ_SEEDS ? 120 : 60;

describe('hand-over fuzz (seeded)', () => {
  it(`keeps every agent, within capacity, where the rules put it, over ${SEEDS} seeds`, async () => {
    for (let seed = 1; seed <= SEEDS; seed++) {
      await run(seed, STEPS);
      await hub!.close();
      hub = undefined;
    }
  }, 300_000);
});
