import { afterEach, describe, expect, it } from 'vitest';
import { rng } from '@cam/testing';
import { REGION_CELL_M, REGION_LAYER_M, StateFrameDecoder, type AgentState, type Region, type WorldSnapshot } from '@cam/protocol';
import { FLUSH_MS } from '../../../src/cam/region-delivery';
import { CamTestHub, announcement, type CamTestClient } from './support/cam-hub';

// Interest management and compact frames on the in-memory hub with a ManualClock: a region
// subscriber gets every state inside its region and none beyond the one-cell margin, at full rate
// near its focus and 1 Hz beyond; moving the region brings the agents that came into it at once;
// whole-world JSON subscribers get what they always got; a slow region subscriber gets the newest
// state of each agent, never a backlog.

const hubs: CamTestHub[] = [];
afterEach(async () => {
  for (const hub of hubs.splice(0)) await hub.close();
});

type Received = Map<string, number[]>; // id -> seqs

/** Decodes every AgentStateFrame a client got (base64 on this JSON test client) into id -> seqs. */
function framesOf(client: CamTestClient, snapshot: WorldSnapshot): Received {
  const ids = new Map<number, string>();
  for (const a of snapshot.agents) ids.set(a.handle!, a.announcement.id);
  for (const a of client.received('AgentAnnouncement')) ids.set(a.handle!, a.id);
  const out: Received = new Map();
  const d = new StateFrameDecoder();
  for (const { frame } of client.received('AgentStateFrame')) {
    d.decode(frame as string);
    expect(d.handleSpace).toBe(snapshot.handleSpace);
    for (let i = 0; i < d.count; i++) {
      const id = ids.get(d.handle[i])!;
      expect(id, `handle ${d.handle[i]}`).toBeDefined();
      (out.get(id) ?? out.set(id, []).get(id)!).push(d.seq[i]);
    }
  }
  return out;
}

/** Distance outside a box, per axis (0 inside). */
function outside(p: readonly number[], box: { min: number[]; max: number[] }): [number, number] {
  const d = (k: number) => Math.max(box.min[k] - p[k], p[k] - box.max[k], 0);
  return [Math.hypot(d(0), d(1)), d(2)];
}

interface World {
  hub: CamTestHub;
  pub: CamTestClient;
  positions: Map<string, [number, number, number]>;
  published: AgentState[];
  publish(rounds: number): Promise<void>;
}

/** 60 agents over a 16 km square, flying slowly east; 10 Hz publishing on the manual clock. */
async function world(): Promise<World> {
  const hub = CamTestHub.create();
  hubs.push(hub);
  const pub = await hub.connect('pub', 'tab');
  const r = rng(14);
  const positions = new Map<string, [number, number, number]>();
  const seqs = new Map<string, number>();
  for (let i = 0; i < 60; i++) {
    const id = `a-${i}`;
    positions.set(id, [(r() * 2 - 1) * 8_000, (r() * 2 - 1) * 8_000, 20 + r() * 500]);
    seqs.set(id, 0);
    await pub.call('Announce', { ...announcement(id, 'pub'), state: { ...announcement(id, 'pub').state, position: positions.get(id)! } });
  }
  const published: AgentState[] = [];
  return {
    hub,
    pub,
    positions,
    published,
    async publish(rounds: number) {
      for (let k = 0; k < rounds; k++) {
        const states: AgentState[] = [];
        for (const [id, p] of positions) {
          p[0] += 2;
          const seq = seqs.get(id)! + 1;
          seqs.set(id, seq);
          states.push({ id, seq, t: seq * 0.1, position: [p[0], p[1], p[2]], velocity: [20, 0, 0], attitude: [0, 0, 0], mode: 'hold' });
        }
        published.push(...states);
        await hub.advance(100);
        pub.send('PublishStates', { states });
        await hub.advance(0);
      }
      // Region messages leave within FLUSH_MS of hub time.
      await hub.advance(FLUSH_MS);
    },
  };
}

describe('region subscriptions (compact frames)', () => {
  it('deliver every state inside the region, none beyond the one-cell margin; JSON whole-world subscribers are unchanged', async () => {
    const w = await world();
    const box = { min: [-3_000, -2_500, 0], max: [2_500, 3_000, 300] };
    const regional = await w.hub.connect('regional', 'external');
    const snapshot = await regional.call('Subscribe', { topics: ['AgentAnnouncement', 'AgentState'], encoding: 'compact', region: { kind: 'box', min: box.min as never, max: box.max as never } });
    expect(snapshot.agents).toHaveLength(60); // the list stays complete
    expect(new Set(snapshot.agents.map((a) => a.handle)).size).toBe(60);
    const json = await w.hub.connect('json', 'external');
    await json.call('Subscribe', { topics: ['AgentState'], batched: true });
    await w.publish(10);

    const got = framesOf(regional, snapshot);
    let inside = 0;
    for (const s of w.published) {
      const [h, v] = outside(s.position, box);
      const seqs = got.get(s.id) ?? [];
      if (h === 0 && v === 0) {
        inside++;
        expect(seqs, `${s.id} seq ${s.seq} inside`).toContain(s.seq);
      } else if (h > REGION_CELL_M * Math.SQRT2 || v > REGION_LAYER_M) {
        expect(seqs, `${s.id} seq ${s.seq} outside the margin`).not.toContain(s.seq);
      }
    }
    expect(inside).toBeGreaterThan(10);
    // No JSON states for the compact subscriber; the JSON subscriber got every state as before.
    expect(regional.received('AgentState')).toHaveLength(0);
    expect(regional.received('AgentStateBatch')).toHaveLength(0);
    const batches = json.received('AgentStateBatch');
    expect(batches).toHaveLength(10);
    expect(batches.flatMap((b) => b.states)).toEqual(w.published);
    expect(json.received('AgentStateFrame')).toHaveLength(0);
  });

  it('send full rate within fullRateWithin of the focus and 1 Hz beyond', async () => {
    const w = await world();
    const region: Region = { kind: 'circle', center: [0, 0], radius: 20_000, floor: 0, ceiling: 1_000, focus: [0, 0, 100], fullRateWithin: 2_000 };
    const sub = await w.hub.connect('lod', 'external');
    const snapshot = await sub.call('Subscribe', { topics: ['AgentState'], encoding: 'compact', region });
    await w.publish(30); // 3 s of hub time at 10 Hz
    const got = framesOf(sub, snapshot);
    let near = 0;
    let far = 0;
    for (const [id, p] of w.positions) {
      const seqs = got.get(id) ?? [];
      const d = Math.hypot(p[0], p[1], p[2] - 100);
      if (d < 2_000) {
        near++;
        expect(seqs, id).toHaveLength(30);
      } else if (d > 2_000 + REGION_CELL_M * 2) {
        far++;
        // The first state of each second of hub time: 3 or 4 seconds touched in 3 s.
        expect(seqs.length, id).toBeGreaterThanOrEqual(3);
        expect(seqs.length, id).toBeLessThanOrEqual(4);
      }
    }
    expect(near).toBeGreaterThan(0);
    expect(far).toBeGreaterThan(30);
  });

  it('bring the agents that came into a moved region at once, with their latest state, and stop those left behind', async () => {
    const w = await world();
    const west = { kind: 'box' as const, min: [-8_000, -8_000, 0] as [number, number, number], max: [-4_000, 8_000, 600] as [number, number, number] };
    const east = { kind: 'box' as const, min: [4_000, -8_000, 0] as [number, number, number], max: [8_000, 8_000, 600] as [number, number, number] };
    const sub = await w.hub.connect('mover', 'external');
    const snapshot = await sub.call('Subscribe', { topics: ['AgentAnnouncement', 'AgentState'], encoding: 'compact', region: west });
    await w.publish(3);
    sub.clearReceived();
    await sub.call('UpdateRegion', { region: east });
    // Before any new state: the latest state (seq 3) of every agent of the east region.
    const entered = framesOf(sub, snapshot);
    const eastIds = [...w.positions].filter(([, p]) => p[0] >= 4_000 + REGION_CELL_M).map(([id]) => id);
    expect(eastIds.length).toBeGreaterThan(5);
    for (const id of eastIds) expect(entered.get(id), id).toEqual([3]);
    sub.clearReceived();
    await w.publish(2);
    const after = framesOf(sub, snapshot);
    for (const [id, p] of w.positions) {
      if (p[0] < -4_000 + REGION_CELL_M - 2 * REGION_CELL_M) expect(after.get(id), `${id} left behind`).toBeUndefined();
      if (p[0] >= 4_000 + REGION_CELL_M) expect(after.get(id), id).toEqual([4, 5]);
    }
    // Back to the whole world: everyone not seen before comes at once.
    sub.clearReceived();
    await sub.call('UpdateRegion', {});
    const all = framesOf(sub, snapshot);
    for (const [id, p] of w.positions) if (p[0] < 3_000) expect(all.get(id), id).toEqual([5]);
  });

  it('keep only the newest state of each agent for a region subscriber that does not read, and send those when it reads again', async () => {
    const w = await world();
    const box = { min: [-8_000, -8_000, 0], max: [8_000, 8_000, 600] };
    const slow = await w.hub.connect('slow', 'external');
    const snapshot = await slow.call('Subscribe', { topics: ['AgentAnnouncement', 'AgentState'], encoding: 'compact', region: { kind: 'box', min: box.min as never, max: box.max as never } });
    await w.publish(1);
    slow.link.block();
    await w.publish(20);
    const frames = slow.received('AgentStateFrame').length;
    slow.clearReceived();
    slow.link.unblock();
    await w.hub.advance(FLUSH_MS);
    await w.hub.advance(FLUSH_MS);
    // What had left before the block, then one message of the newest states: no backlog of 20 rounds.
    expect(frames).toBeGreaterThanOrEqual(1);
    const got = framesOf(slow, snapshot);
    const inside = [...w.positions].filter(([, p]) => outside(p, box)[0] === 0 && outside(p, box)[1] === 0);
    expect(inside.length).toBeGreaterThan(20);
    for (const [id] of inside) {
      const seqs = got.get(id) ?? [];
      // The newest (21) arrives; of the 20 rounds behind it, at most the one queued when the link blocked.
      expect(seqs, id).toContain(21);
      expect(seqs.length, id).toBeLessThanOrEqual(2);
    }
  });

  it('refuses a region with agentIds, a region too large, and UpdateRegion without a state subscription', async () => {
    const w = await world();
    const c = await w.hub.connect('bad', 'external');
    await expect(c.call('UpdateRegion', {})).rejects.toThrow('RegionUpdate: region: this connection has no state subscription');
    await expect(c.call('Subscribe', { topics: ['AgentState'], agentIds: ['a-1'], region: { kind: 'circle', center: [0, 0], radius: 10 } })).rejects.toThrow(
      'Subscription: region: cannot be combined with agentIds',
    );
    await expect(c.call('Subscribe', { topics: ['AgentState'], region: { kind: 'circle', center: [0, 0], radius: 900_000 } })).rejects.toThrow(/Subscription: region: meets \d+ grid cells .* at most 100000/);
    // The hub goes on serving the connection.
    expect((await c.call('Subscribe', { topics: ['AgentState'], region: { kind: 'circle', center: [0, 0], radius: 1_000 } })).agents).toHaveLength(60);
  });

  it('look up subscribers once per occupied cell, whatever the number of regions', async () => {
    const lookups = async (regions: number): Promise<number> => {
      const w = await world();
      for (let k = 0; k < regions; k++) {
        const c = await w.hub.connect(`far-${k}`, 'external');
        // Regions away from every agent: they must cost the publisher nothing per state.
        await c.call('Subscribe', { topics: ['AgentState'], encoding: 'compact', region: { kind: 'circle', center: [40_000 + k * 3_000, 40_000], radius: 1_000 } });
      }
      const interest = w.hub.cam.localFanout.interest;
      const at = interest.at.bind(interest);
      let calls = 0;
      interest.at = (cell) => {
        calls++;
        return at(cell);
      };
      await w.publish(1);
      return calls;
    };
    const one = await lookups(1);
    expect(one).toBeGreaterThan(0);
    expect(one).toBeLessThanOrEqual(60); // at most one per cell of the batch
    expect(await lookups(40)).toBe(one);
  });

  it('JSON region subscribers get AgentStateBatch messages of their region', async () => {
    const w = await world();
    const box = { min: [0, 0, 0], max: [8_000, 8_000, 600] };
    const sub = await w.hub.connect('jsonregion', 'external');
    await sub.call('Subscribe', { topics: ['AgentState'], batched: true, region: { kind: 'box', min: box.min as never, max: box.max as never } });
    await w.publish(2);
    const states = sub.received('AgentStateBatch').flatMap((b) => b.states);
    const expected = w.published.filter((s) => outside(s.position, box)[0] === 0);
    for (const s of expected) expect(states).toContainEqual(s);
    for (const s of states) expect(outside(s.position, box)[0]).toBeLessThanOrEqual(REGION_CELL_M * Math.SQRT2);
  });
});
