// The worker hand-over on the in-memory pair and a ManualClock: grace period, clean close, placement
// by capacity, held agents, late workers, the retry interval, a tab that comes back in time. Then the
// policy alone (no hub), and the placement rule.
import { afterEach, describe, expect, it } from 'vitest';
import { DEFAULT_WORLD, type AdoptAgents } from '@cam/protocol';
import { WorkerHandover } from '../../../src/cam/handover/policy';
import { placeAgents } from '../../../src/cam/handover/placement';
import { MemoryWorldStore } from '../../../src/cam/memory-store';
import { OwnershipService } from '../../../src/cam/ownership';
import type { Session } from '../../../src/cam/session';
import { ManualClock } from '../../../src/signalr/clock';
import { CamTestHub, announcement, state, type CamTestClient } from './support/cam-hub';
import { RecordingFanout } from './support/recording-fanout';

const GRACE = 3_000;
const RETRY = 1_000;

let hub: CamTestHub;
afterEach(async () => {
  await hub?.close();
});

async function tabWith(ownerId: string, ids: string[]): Promise<CamTestClient> {
  const tab = await hub.connect(ownerId);
  for (const id of ids) await tab.call('Announce', announcement(id, ownerId));
  return tab;
}

/** agent id -> ownerId, as the registry has it. */
async function owners(): Promise<Record<string, string>> {
  const { agents } = await hub.cam.store.contents();
  return Object.fromEntries(agents.map((a) => [a.announcement.id, a.ownerId]).sort());
}

function adopted(worker: CamTestClient): string[] {
  return worker.received('AdoptAgents').flatMap((a) => a.agents.map((s) => s.announcement.id));
}

describe('hand-over over the pair', () => {
  it('an abrupt loss waits out the grace period, then the worker adopts with the last state, command and state time', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['OwnershipChanged', 'AgentRemoved'] });
    const worker = await hub.connect('worker-1', 'worker', { capacity: 10 });
    const tab = await tabWith('tab-1', ['a1', 'a2']);
    hub.clock.advance(10);
    await tab.call('PublishState', state('a1', 7));
    const stateAt = hub.clock.now();
    await watcher.call('SendCommand', { agentId: 'a1', command: { kind: 'hold' }, issuedBy: 'watcher' });

    tab.drop();
    await hub.settle();
    expect(await owners()).toEqual({ a1: 'tab-1', a2: 'tab-1' });
    await hub.advance(GRACE - 1);
    expect(worker.received('AdoptAgents')).toEqual([]);
    expect(watcher.received('OwnershipChanged')).toEqual([]);

    await hub.advance(1);
    expect(await owners()).toEqual({ a1: 'worker-1', a2: 'worker-1' });
    const [adoption] = worker.received('AdoptAgents');
    expect(adoption.reason).toBe('owner-left');
    expect(adoption.hubTime).toBe(hub.clock.now());
    const a1 = adoption.agents.find((a) => a.announcement.id === 'a1')!;
    expect(a1).toMatchObject({ announcement: { ownerId: 'worker-1', ownerKind: 'worker', epoch: 2 }, state: { seq: 7 }, command: { kind: 'hold' }, receivedAt: stateAt });
    expect(watcher.received('OwnershipChanged').map((e) => [e.id, e.reason, e.previousOwnerId, e.epoch])).toEqual([
      ['a1', 'owner-left', 'tab-1', 2],
      ['a2', 'owner-left', 'tab-1', 2],
    ]);
    expect(watcher.received('AgentRemoved')).toEqual([]);
    expect(hub.handover!.homeOf('a1')).toBe('tab-1');
  });

  it('a clean close hands over at once, with no timer left behind', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const worker = await hub.connect('worker-1', 'worker', { capacity: 10 });
    const tab = await tabWith('tab-1', ['a1']);
    const timers = hub.clock.pendingTimers;
    tab.close();
    await hub.settle();
    expect(adopted(worker)).toEqual(['a1']);
    expect(hub.clock.pendingTimers).toBe(timers);
  });

  it('spreads agents by free capacity, never past it, and holds the rest', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const w1 = await hub.connect('worker-1', 'worker', { capacity: 2 });
    const w2 = await hub.connect('worker-2', 'worker', { capacity: 3 });
    const tab = await tabWith('tab-1', ['a1', 'a2', 'a3', 'a4']);
    tab.close();
    await hub.settle();
    // Most room first; a tie goes to the worker listed first.
    expect(adopted(w2)).toEqual(['a1', 'a3']);
    expect(adopted(w1)).toEqual(['a2', 'a4']);

    const other = await tabWith('tab-2', ['b1', 'b2']);
    other.close();
    await hub.settle();
    expect(adopted(w2)).toEqual(['a1', 'a3', 'b1']);
    expect(adopted(w1)).toEqual(['a2', 'a4']);
    expect(hub.handover!.heldAgents()).toEqual(['b2']);
    expect((await owners()).b2).toBe('tab-2');
  });

  it('with no worker the agents are held, not removed; a worker that says Hello later adopts them', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['AgentRemoved', 'OwnershipChanged'] });
    const tab = await tabWith('tab-1', ['a1', 'a2']);
    tab.close();
    await hub.settle();
    await hub.advance(5 * RETRY);
    expect(hub.handover!.heldCount()).toBe(2);
    expect(await owners()).toEqual({ a1: 'tab-1', a2: 'tab-1' });
    expect(watcher.raw.received).toEqual([]);
    expect(await hub.metrics.registry.getSingleMetricAsString('cam_handover_held_agents')).toMatch(/cam_handover_held_agents 2$/m);

    const worker = await hub.connect('worker-1', 'worker', { capacity: 5 });
    expect(adopted(worker)).toEqual(['a1', 'a2']);
    expect(hub.handover!.heldCount()).toBe(0);
    expect(watcher.received('OwnershipChanged').map((e) => e.reason)).toEqual(['owner-left', 'owner-left']);
  });

  it('held agents are offered again every retry interval once a worker has room', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const worker = await hub.connect('worker-1', 'worker', { capacity: 1 });
    const tab = await tabWith('tab-1', ['a1', 'a2']);
    tab.close();
    await hub.settle();
    expect(adopted(worker)).toEqual(['a1']);
    expect(hub.handover!.heldAgents()).toEqual(['a2']);

    // The worker ends a1: room for one, but nothing moves before the next retry.
    await worker.call('RemoveAgent', { id: 'a1', reason: 'removed' });
    await hub.advance(RETRY - 1);
    expect(adopted(worker)).toEqual(['a1']);
    await hub.advance(1);
    expect(adopted(worker)).toEqual(['a1', 'a2']);
    expect(hub.handover!.heldCount()).toBe(0);
  });

  it('a tab back within the grace period keeps its agents (new epoch, in its snapshot); the timer then moves nothing', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const worker = await hub.connect('worker-1', 'worker', { capacity: 10 });
    const tab = await tabWith('tab-1', ['a1', 'a2']);
    tab.drop();
    await hub.settle();
    await hub.advance(GRACE / 2);

    const back = await hub.connect('tab-1');
    const snapshot = await back.call('Subscribe', { topics: ['AgentAnnouncement'] });
    expect(snapshot.agents.map((a) => [a.announcement.id, a.announcement.ownerId, a.epoch])).toEqual([
      ['a1', 'tab-1', 2],
      ['a2', 'tab-1', 2],
    ]);
    expect((await hub.cam.store.agentsOfConnection(back.connectionId)).map((a) => a.announcement.id)).toEqual(['a1', 'a2']);
    await hub.advance(2 * GRACE);
    expect(worker.received('AdoptAgents')).toEqual([]);
    expect(await owners()).toEqual({ a1: 'tab-1', a2: 'tab-1' });
    await back.call('PublishState', state('a1', 1, { epoch: 2 }));
  });

  it('a tab back after the hand-over takes its agents home from the worker', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const worker = await hub.connect('worker-1', 'worker', { capacity: 10 });
    const tab = await tabWith('tab-1', ['a1']);
    tab.close();
    await hub.settle();
    expect(adopted(worker)).toEqual(['a1']);
    await worker.call('PublishState', state('a1', 1, { epoch: 2 }));
    await worker.call('Subscribe', { topics: ['OwnershipChanged'] });

    const back = await hub.connect('tab-1');
    expect(await hub.cam.store.getAgent('a1')).toMatchObject({ ownerId: 'tab-1', connectionId: back.connectionId, epoch: 3 });
    expect(worker.received('OwnershipChanged')).toEqual([{ id: 'a1', ownerId: 'tab-1', ownerKind: 'tab', epoch: 3, reason: 'reclaimed', previousOwnerId: 'worker-1' }]);
    await expect(worker.call('PublishState', state('a1', 2, { epoch: 2 }))).rejects.toThrow(/owned by 'tab-1', not by 'worker-1'/);
  });

  it("a worker's agents move to another worker at once, even when it is lost abruptly", async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const w1 = await hub.connect('worker-1', 'worker', { capacity: 10 });
    const tab = await tabWith('tab-1', ['a1']);
    tab.close();
    await hub.settle();
    const w2 = await hub.connect('worker-2', 'worker', { capacity: 10 });
    w1.drop();
    await hub.settle();
    expect(w2.received('AdoptAgents').map((a) => [a.reason, a.agents.map((s) => [s.announcement.id, s.announcement.epoch])])).toEqual([
      ['worker-left', [['a1', 3]]],
    ]);
    // It still goes home to the tab, not to the first worker.
    expect(hub.handover!.homeOf('a1')).toBe('tab-1');
  });

  it('ReleaseAgents hands the caller’s agents to a worker with reason assigned', async () => {
    hub = CamTestHub.create({ handover: { graceMs: GRACE, retryMs: RETRY } });
    const worker = await hub.connect('worker-1', 'worker', { capacity: 10 });
    const tab = await tabWith('tab-1', ['a1', 'a2']);
    await tab.call('ReleaseAgents', { ids: ['a2'] });
    expect(worker.received('AdoptAgents').map((a) => [a.reason, a.agents.map((s) => s.announcement.id)])).toEqual([['assigned', ['a2']]]);
    expect(await owners()).toEqual({ a1: 'tab-1', a2: 'worker-1' });
  });
});

describe('WorkerHandover alone', () => {
  const tab: Session = { connectionId: 'c-tab', ownerId: 'tab-1', ownerKind: 'tab', protocol: 'json', since: 0 };
  const worker: Session = { connectionId: 'c-w', ownerId: 'w-1', ownerKind: 'worker', capacity: 5, protocol: 'json', since: 0 };

  function setup() {
    const clock = new ManualClock();
    const store = new MemoryWorldStore(DEFAULT_WORLD, clock);
    const ownership = new OwnershipService(store, new RecordingFanout());
    const delivered: { connectionId: string; adoption: AdoptAgents }[] = [];
    const handover = new WorkerHandover(store, (connectionId, adoption) => delivered.push({ connectionId, adoption }), { clock, graceMs: GRACE, retryMs: RETRY });
    ownership.setPolicy(handover);
    return { clock, store, ownership, delivered, handover };
  }

  it('arms one grace timer per lost owner on its clock, and fires it only when the clock gets there', async () => {
    const { clock, store, ownership, delivered, handover } = setup();
    await store.putSession(tab);
    await ownership.announce(tab, announcement('a1', 'tab-1'));
    await store.putSession(worker);
    await store.deleteSession(tab.connectionId);
    const before = clock.pendingTimers;
    await ownership.connectionClosed(tab, false);
    expect(clock.pendingTimers).toBe(before + 1);
    clock.advance(GRACE - 1);
    await handover.idle();
    expect(delivered).toEqual([]);
    clock.advance(1);
    await handover.idle();
    expect(delivered.map((d) => [d.connectionId, d.adoption.hubTime, d.adoption.agents.length])).toEqual([['c-w', clock.now(), 1]]);
    expect(clock.pendingTimers).toBe(before);
    handover.dispose();
  });

  it('dispose cancels the retry and every grace timer', async () => {
    const { clock, store, ownership, handover } = setup();
    await store.putSession(tab);
    await ownership.announce(tab, announcement('a1', 'tab-1'));
    await ownership.connectionClosed(tab, false);
    expect(clock.pendingTimers).toBe(2);
    handover.dispose();
    expect(clock.pendingTimers).toBe(0);
  });

  it('refuses a negative grace period and a retry interval that is not positive, naming the option', () => {
    const store = new MemoryWorldStore(DEFAULT_WORLD);
    expect(() => new WorkerHandover(store, () => {}, { graceMs: -1 })).toThrow('handover graceMs must be a number >= 0, got -1');
    expect(() => new WorkerHandover(store, () => {}, { retryMs: 0, clock: new ManualClock() })).toThrow('handover retryMs must be a number > 0, got 0');
  });
});

describe('placeAgents', () => {
  it('gives each agent to the worker with the most free room, ties to the first, never past capacity', () => {
    const { assigned, unplaced } = placeAgents(['a', 'b', 'c', 'd', 'e', 'f'], [
      { connectionId: 'w1', capacity: 3, load: 1 },
      { connectionId: 'w2', capacity: 2, load: 0 },
      { connectionId: 'w3', capacity: 1, load: 4 },
    ]);
    expect(Object.fromEntries(assigned)).toEqual({ w1: ['a', 'c'], w2: ['b', 'd'] });
    expect(unplaced).toEqual(['e', 'f']);
  });

  it('with no workers everything is unplaced', () => {
    expect(placeAgents(['a'], [])).toEqual({ assigned: new Map(), unplaced: ['a'] });
  });
});
