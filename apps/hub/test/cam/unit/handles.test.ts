// Agent handles taken back: AgentHandles alone on a test clock (reuse after the delay, oldest first,
// only through announcements, pinned by snapshot builds), LocalFanout over a HubContext that records
// sends (a removal clears the index slot and the pending region marks before the handle cools off; a
// late state of a removed agent goes nowhere; whole-world frames are keyed by the delay's period),
// and the snapshot builder over a store whose read is held (an agent removed meanwhile keeps the
// handle it had, and that handle is not given to anyone until the build is done), and RedisFanout
// fed messages of another process (its removals let handles go; a resync lets go of a lost one); then
// the hub's other ways out of the world (owner-left, held-TTL expiry) and a hand-over, in memory.
import { describe, expect, it } from 'vitest';
import { DEFAULT_WORLD, StateFrameDecoder, type AgentSnapshot, type AgentState, type Region, type WorldSnapshot } from '@cam/protocol';
import { CamMetrics } from '../../../src/metrics';
import { ManualClock } from '../../../src/signalr/clock';
import { AgentHandles, HANDLE_REUSE_DELAY_MS } from '../../../src/cam/handles';
import { LocalFanout } from '../../../src/cam/local-fanout';
import { FLUSH_MS } from '../../../src/cam/region-delivery';
import { MemoryWorldStore } from '../../../src/cam/memory-store';
import { snapshotBuilder } from '../../../src/cam/snapshots';
import type { WorldContents, WorldStore } from '../../../src/cam/store';
import { RedisFanout } from '../../../src/cam/redis-fanout';
import { keysFor } from '../../../src/cam/redis/keys';
import { CamTestHub } from './support/cam-hub';
import { RecordingHub } from './support/recording-hub';
import { announcement, state } from './support/samples';

const D = HANDLE_REUSE_DELAY_MS;

function handlesOn(clock = new ManualClock()) {
  return { clock, handles: new AgentHandles(7, { clock }) };
}

describe('AgentHandles', () => {
  it('gives a released handle again only after the delay, oldest released first', () => {
    const { clock, handles } = handlesOn();
    expect(D).toBe(10_000);
    expect(['a', 'b', 'c'].map((id) => handles.announced(id))).toEqual([1, 2, 3]);
    handles.release('b');
    clock.advance(1);
    handles.release('a');
    expect(handles.get('a')).toBeUndefined();
    expect(handles.peek('a')).toBe(1);
    expect(handles.removed('a')).toBe(true);
    expect([handles.size, handles.cooling]).toEqual([1, 2]);

    clock.advance(D - 2);
    expect(handles.announced('d')).toBe(4); // b's delay is not over
    clock.advance(1);
    expect(handles.announced('e')).toBe(2); // b's, released first
    expect(handles.announced('f')).toBe(5); // a's delay ends 1 ms later
    clock.advance(1);
    expect(handles.announced('g')).toBe(1);
    expect(handles.peek('a')).toBeUndefined();
    expect(handles.removed('a')).toBe(false);
    expect([handles.size, handles.cooling, handles.end]).toEqual([5, 0, 6]);
  });

  it('never gives a released handle to a state or a snapshot (`of`), and an agent announced again keeps its handle', () => {
    const { clock, handles } = handlesOn();
    handles.announced('a');
    expect(handles.announced('a')).toBe(1);
    handles.release('a');
    clock.advance(D);
    expect(handles.of('x')).toBe(2);
    expect(handles.of('x')).toBe(2);
    expect(handles.cooling).toBe(1);
    // Removed and announced again: a handle of its own (here the one that cooled off), no longer removed.
    expect(handles.announced('a')).toBe(1);
    expect(handles.removed('a')).toBe(false);
    handles.release('a');
    expect(handles.announced('a')).toBe(3); // its own is cooling off again
    expect(handles.peek('a')).toBe(3);
    handles.release('a');
    clock.advance(D);
    // Two entries for one id: both handles go out again, the older first; the id is not `removed` after the last.
    expect(handles.announced('b')).toBe(1);
    expect(handles.removed('a')).toBe(true);
    expect(handles.announced('c')).toBe(3);
    expect(handles.removed('a')).toBe(false);
  });

  it('keeps every handle released during a pin from reuse until the pin ends, whatever the delay', () => {
    const { clock, handles } = handlesOn();
    for (const id of ['a', 'b', 'c']) handles.announced(id);
    handles.release('a');
    const unpin = handles.pin();
    handles.release('b');
    const second = handles.pin();
    handles.release('c');
    clock.advance(10 * D);
    expect(handles.announced('d')).toBe(1); // released before the pin began
    expect(handles.announced('e')).toBe(4);
    second();
    expect(handles.announced('f')).toBe(5); // the first pin still holds b (and c behind it)
    unpin();
    unpin(); // once only
    expect(handles.announced('g')).toBe(2);
    expect(handles.announced('h')).toBe(3);
  });

  it('holds the live agents plus the removals of one delay, however many ids come and go', () => {
    const { clock, handles } = handlesOn();
    // 100,000 fresh ids, 5 live at once, one removal per 10 ms of hub time: 1,000 per delay.
    for (let i = 0; i < 100_000; i++) {
      handles.announced(`id-${i}`);
      if (i >= 5) handles.release(`id-${i - 5}`);
      clock.advance(10);
    }
    expect(handles.size).toBe(5);
    expect(handles.end - 1).toBeLessThanOrEqual(5 + D / 10 + 1);
    expect(handles.cooling).toBeLessThanOrEqual(D / 10 + 1);
  });

  it('refuses a delay that is not a positive number of ms', () => {
    expect(() => new AgentHandles(1, { reuseDelayMs: 0 })).toThrow(/reuseDelayMs must be a number of ms > 0, got 0/);
    expect(() => new AgentHandles(1, { reuseDelayMs: Number.NaN })).toThrow(/reuseDelayMs/);
  });
});

const BOX: Region = { kind: 'box', min: [-1_000, -1_000, 0], max: [1_000, 1_000, 400] };

function fanoutOn() {
  const hub = new RecordingHub();
  const clock = new ManualClock();
  const fanout = new LocalFanout(() => hub.context, new CamMetrics({ defaultMetrics: false }), { clock });
  return { hub, clock, fanout };
}

/** The handles of every frame a connection got, in order. */
function frameHandles(hub: RecordingHub, connectionId: string): number[][] {
  const d = new StateFrameDecoder();
  return hub.of<{ frame: Uint8Array }>(connectionId, 'AgentStateFrame').map(({ frame }) => {
    const n = d.decode(frame);
    return Array.from(d.handle.subarray(0, n));
  });
}

describe('LocalFanout with handles taken back', () => {
  it('clears the index slot and the pending region marks of a removed agent before its handle cools off, and drops its late states', () => {
    const { hub, clock, fanout } = fanoutOn();
    fanout.subscribe('region', { topics: ['AgentAnnouncement', 'AgentRemoved', 'AgentState'], encoding: 'compact', region: BOX });
    fanout.subscribe('world', { topics: ['AgentAnnouncement', 'AgentRemoved', 'AgentState'], encoding: 'compact' });
    fanout.publishEvent('AgentAnnouncement', announcement('a', 'o'));
    fanout.publishEvent('AgentAnnouncement', announcement('b', 'o'));
    const [ha, hb] = [fanout.handles.get('a')!, fanout.handles.get('b')!];
    expect(hub.of<{ handle: number }>('region', 'AgentAnnouncement').map((a) => a.handle)).toEqual([ha, hb]);
    fanout.publishStates([state('a', 1), state('b', 1)], 'pub');
    // Removed before the region flush: its mark goes, its slot goes, then the handle cools off.
    fanout.publishEvent('AgentRemoved', { id: 'a', reason: 'removed' });
    expect(fanout.index.has(ha)).toBe(false);
    expect(fanout.index.size).toBe(1);
    expect(fanout.handles.get('a')).toBeUndefined();
    expect(fanout.handles.peek('a')).toBe(ha);
    clock.advance(FLUSH_MS);
    expect(frameHandles(hub, 'region')).toEqual([[hb]]);
    // A state of it taken in before the removal and delivered after: nobody gets it, nothing holds a handle for it.
    fanout.publishStates([state('a', 2), state('b', 2)], 'pub');
    fanout.publishStates([state('a', 3)], 'pub');
    clock.advance(FLUSH_MS);
    expect(frameHandles(hub, 'world')).toEqual([[ha, hb], [hb]]);
    expect(frameHandles(hub, 'region')).toEqual([[hb], [hb]]);
    expect(fanout.index.has(ha)).toBe(false);
    expect(fanout.handles.get('a')).toBeUndefined();
    expect(fanout.handles.end).toBe(3);

    // After the delay the next announced agent gets it; region and world frames name it for that agent.
    clock.advance(D);
    fanout.publishEvent('AgentAnnouncement', announcement('c', 'o'));
    expect(fanout.handles.get('c')).toBe(ha);
    fanout.publishStates([state('c', 1)], 'pub');
    clock.advance(FLUSH_MS);
    expect(frameHandles(hub, 'region').at(-1)).toEqual([ha]);
    expect(frameHandles(hub, 'world').at(-1)).toEqual([ha]);
    // The announcement went out before the frames naming the handle again.
    const order = (hub.sent.get('world') ?? []).map((s) => s.method);
    expect(order.slice(-2)).toEqual(['AgentAnnouncement', 'AgentStateFrame']);
  });

  it('keys whole-world frames by the reuse delay’s period, so a frame built after a reuse never replaces a queued one from before it', () => {
    const { hub, clock, fanout } = fanoutOn();
    fanout.subscribe('world', { topics: ['AgentState'], encoding: 'compact' });
    fanout.publishEvent('AgentAnnouncement', announcement('a', 'o'));
    const keys = () => (hub.sent.get('world') ?? []).filter((s) => s.method === 'AgentStateFrame').map((s) => s.options?.coalesceKey);
    fanout.publishStates([state('a', 1)], 'pub');
    clock.advance(D / 2);
    fanout.publishStates([state('a', 2)], 'pub');
    clock.advance(D);
    fanout.publishStates([state('a', 3)], 'pub');
    const [k1, k2, k3] = keys();
    // Within one period the same key (a newer frame replaces a queued one); a period later another.
    expect(k1 === k2 || k2 === k3).toBe(true);
    expect(k1).not.toBe(k3);
    expect(k1!.startsWith('AgentStateFrame:pub:a:1:')).toBe(true);
  });
});

describe('snapshots while agents are removed', () => {
  it('names an agent removed during the build by the handle it had, without holding it, and that handle waits for the build', async () => {
    const clock = new ManualClock();
    const store = new MemoryWorldStore(DEFAULT_WORLD, clock);
    const handles = new AgentHandles(9, { clock });
    const owner = { ownerId: 'o', ownerKind: 'tab' as const, connectionId: 'c1' };
    for (const id of ['a', 'b']) {
      await store.claimAgent(announcement(id, 'o'), owner);
      handles.announced(id);
    }
    // An agent of the store from before this process knew it: no handle yet.
    await store.claimAgent(announcement('old', 'o'), owner);
    let open!: () => void;
    const gate = new Promise<void>((resolve) => (open = resolve));
    const held: WorldStore = Object.assign(Object.create(store) as MemoryWorldStore, {
      contents: async (ids?: ReadonlySet<string>) => {
        const read = await store.contents(ids);
        await gate;
        return read;
      },
    });
    const build = snapshotBuilder(held, () => clock.now(), handles);
    const building = build();
    await Promise.resolve();
    // Removed while the store's reading is on its way back.
    await store.removeAgent('a', null);
    handles.release('a');
    clock.advance(2 * D);
    expect(handles.announced('n')).toBe(3); // not a's: the build may name it
    open();
    // Each agent of the snapshot is a PreEncoded entry of its own.
    const agents = ((await building).value as { agents: { value: AgentSnapshot & { handle?: number } }[] }).agents.map((e) => e.value);
    const named = Object.fromEntries(agents.map((e) => [e.announcement.id, e.handle]));
    expect(named).toEqual({ a: 1, b: 2, old: 4 });
    expect(agents.find((e) => e.announcement.id === 'a')!.announcement.handle).toBe(1);
    expect(handles.get('a')).toBeUndefined();
    expect(handles.size).toBe(3); // b, n and old: none for a
    // The build is done: a's handle goes to the next announced agent.
    expect(handles.announced('m')).toBe(1);
  });
});

describe('RedisFanout with handles', () => {
  it('lets a handle go on a removal from another process, drops that agent’s late states, and on resync lets go of one whose removal was lost', async () => {
    const { hub, fanout: local } = fanoutOn();
    const keys = keysFor('t:');
    let contents: WorldContents = { agents: [], zones: [], convoys: [], operations: [] };
    const redis = new RedisFanout(local, {
      processId: 'p1',
      keys,
      publisher: { sendCommand: async () => 1 },
      processOf: async () => undefined,
      isLocal: () => true,
      contents: async () => contents,
    });
    const channels = redis.channels();
    let q = 0;
    const event = (topic: string, payload: { id: string; reason?: string }) => channels[keys.eventsChannel](Buffer.from(`p2\n${JSON.stringify({ q: ++q, topic, payload, agentId: payload.id })}`));
    let sq = 0;
    const states = (...list: AgentState[]) => channels[keys.statesChannel](Buffer.from(`p2\n${JSON.stringify({ q: ++sq, b: [['c2', list]] })}`));
    local.subscribe('world', { topics: ['AgentAnnouncement', 'AgentRemoved', 'AgentState'], encoding: 'compact' });

    event('AgentAnnouncement', announcement('r1', 'o'));
    const h = local.handles.get('r1')!;
    states(state('r1', 1));
    event('AgentRemoved', { id: 'r1', reason: 'removed' });
    expect([local.handles.get('r1'), local.handles.removed('r1'), local.index.size]).toEqual([undefined, true, 0]);
    states(state('r1', 2)); // sent by p2 before the removal, arrived after it
    expect(frameHandles(hub, 'world')).toEqual([[h]]);
    expect(local.index.size).toBe(0);

    // A snapshot named s1 (a handle, no announcement seen here); its removal was lost while Redis was away.
    const hs = local.handles.of('s1');
    event('AgentAnnouncement', announcement('r2', 'o'));
    contents = { ...contents, agents: [await liveRecord('r2')] };
    await redis.resync();
    expect(local.handles.get('s1')).toBeUndefined();
    expect(local.handles.peek('s1')).toBe(hs);
    expect(local.handles.get('r2')).toBeDefined();
    // Told once each: r1 at its removal, s1 at the resync; r2 lives.
    expect(hub.of<{ id: string }>('world', 'AgentRemoved').map((r) => r.id)).toEqual(['r1', 's1']);
  });
});

/** A store record of a live agent. */
async function liveRecord(id: string) {
  const store = new MemoryWorldStore(DEFAULT_WORLD, new ManualClock());
  const claim = await store.claimAgent(announcement(id, 'o'), { ownerId: 'o', ownerKind: 'tab', connectionId: 'c2' });
  if (!claim.ok) throw new Error('claim');
  return claim.record;
}

describe('every way an agent leaves the world lets its handle go; a hand-over keeps it', () => {
  it('owner-left and held-TTL expiry release the handle; a worker adopting the agents keeps theirs', async () => {
    // No worker: an owner's agents leave with it (owner-left).
    let hub = CamTestHub.create();
    try {
      const tab = await hub.connect('tab-l');
      for (const id of ['l1', 'l2']) await tab.call('Announce', announcement(id, 'tab-l'));
      const handles = hub.cam.localFanout.handles;
      expect(handles.size).toBe(2);
      tab.close();
      await hub.settle();
      expect([handles.size, handles.cooling, handles.removed('l1'), handles.removed('l2')]).toEqual([0, 2, true, true]);
      expect(hub.cam.localFanout.index.size).toBe(0);
    } finally {
      await hub.close();
    }

    // Hand-over: the worker's agents keep their handles; with no room, held agents expire and let theirs go.
    hub = CamTestHub.create({ handover: { graceMs: 0, retryMs: 1_000, heldTtlMs: 5_000 } });
    try {
      const worker = await hub.connect('worker-h', 'worker', { capacity: 1 });
      const tab = await hub.connect('tab-h');
      for (const id of ['h1', 'h2']) await tab.call('Announce', announcement(id, 'tab-h'));
      const handles = hub.cam.localFanout.handles;
      const before = { h1: handles.get('h1'), h2: handles.get('h2') };
      tab.close();
      await hub.settle();
      const adopted = worker.received('AdoptAgents').flatMap((a) => a.agents.map((s) => s.announcement.id));
      expect(adopted).toHaveLength(1);
      const kept = adopted[0] as 'h1' | 'h2';
      const held = kept === 'h1' ? 'h2' : 'h1';
      expect(handles.get(kept)).toBe(before[kept]);
      expect(handles.get(held)).toBe(before[held]);
      for (let t = 0; t < 6_000; t += 1_000) {
        await worker.call('Time');
        await hub.advance(1_000);
      }
      expect(handles.get(kept)).toBe(before[kept]);
      expect([handles.get(held), handles.removed(held), handles.cooling]).toEqual([undefined, true, 1]);
    } finally {
      await hub.close();
    }
  });
});

describe('a snapshot caller pins the handles until its bytes exist', () => {
  it('a handle released while the caller’s snapshot is encoded (its build done) goes to nobody until it is; no pin outlives its caller', async () => {
    const hub = CamTestHub.create();
    try {
      const handles = hub.cam.localFanout.handles;
      const owner = { ownerId: 'o', ownerKind: 'tab' as const, connectionId: 'elsewhere' };
      // Enough agents that the snapshot is encoded a slice at a time, over several turns of the loop.
      for (let i = 0; i < 3_000; i++) {
        const claim = await hub.cam.store.claimAgent(announcement(`s${i}`, 'o'), owner);
        if (claim.ok) hub.cam.fanout.publishEvent('AgentAnnouncement', claim.record.announcement);
      }
      const viewer = await hub.connect('viewer-p', 'external');
      const answer = viewer.invoke('GetSnapshot');
      viewer.link.deliverToServer();
      // The build is done (its own pin ended), the caller's bytes are not yet: the caller's pin holds.
      const turn = () => new Promise<void>((resolve) => setImmediate(resolve));
      let turns = 0;
      while (!(hub.cam.snapshots.builds === 1 && handles.pinned === 1)) {
        if (++turns > 1_000) throw new Error(`never saw the caller's pin alone (pinned ${handles.pinned}, builds ${hub.cam.snapshots.builds})`);
        await turn();
      }
      const h0 = handles.get('s0')!;
      await hub.cam.store.removeAgent('s0', null);
      hub.cam.fanout.publishEvent('AgentRemoved', { id: 's0', reason: 'removed' });
      hub.clock.advance(D);
      hub.cam.fanout.publishEvent('AgentAnnouncement', announcement('n1', 'o'));
      expect(handles.get('n1')).toBe(3_001);
      // Released while the caller's bytes are made, delay over: still not given (n1 got a new one).
      const snapshot = await answered(hub, answer);
      // The snapshot names s0 by it; now that it is queued, the next announced agent gets it.
      expect(snapshot.agents.find((e) => e.announcement.id === 's0')?.handle).toBe(h0);
      expect(snapshot.agents).toHaveLength(3_000);
      expect(handles.pinned).toBe(0);
      hub.cam.fanout.publishEvent('AgentAnnouncement', announcement('n2', 'o'));
      expect(handles.get('n2')).toBe(h0);

      // A caller that leaves with its snapshot on its way, and one that calls again, hold no pin afterwards.
      const leaving = await hub.connect('viewer-q', 'external');
      void leaving.invoke('Subscribe', { topics: ['AgentAnnouncement'] }).catch(() => undefined);
      leaving.link.deliverToServer();
      leaving.drop();
      const again = await hub.connect('viewer-r', 'external');
      await answered(hub, again.invoke('Subscribe', { topics: ['AgentState'], agentIds: ['s1', 's2'] }));
      await answered(hub, again.invoke('GetSnapshot'));
      await hub.settle();
      expect(handles.pinned).toBe(0);
    } finally {
      await hub.close();
    }
  });
});

/** Settles the in-memory network until `call` is answered: a snapshot is encoded over turns of the loop with nothing on the wire meanwhile. */
async function answered<T>(hub: CamTestHub, call: Promise<T>): Promise<T> {
  let done = false;
  const result = call.finally(() => (done = true));
  result.catch(() => undefined);
  for (let i = 0; !done; i++) {
    if (i > 1_000) throw new Error('no answer after 1,000 settles');
    await hub.settle();
  }
  return result;
}
