// Ownership on the in-memory pair (announce, refusals that leave the registry untouched), and the
// OwnershipService alone over a memory store and a recording fan-out (no hub).
import { afterEach, describe, expect, it } from 'vitest';
import { DEFAULT_WORLD, type OwnershipChanged } from '@cam/protocol';
import { MemoryWorldStore } from '../../../src/cam/memory-store';
import { OwnershipService, type HandoverPolicy, type OwnerGone } from '../../../src/cam/ownership';
import type { Session } from '../../../src/cam/session';
import { ManualClock } from '../../../src/signalr/clock';
import { CamTestHub, announcement, state } from './support/cam-hub';
import { RecordingFanout } from './support/recording-fanout';

let hub: CamTestHub;
afterEach(async () => {
  await hub?.close();
});

describe('ownership over the pair', () => {
  it('announce registers the agent at epoch 1 and tells subscribers; a re-announce on the same connection keeps it', async () => {
    hub = CamTestHub.create();
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['AgentAnnouncement', 'OwnershipChanged'] });
    const tab = await hub.connect('tab-1');
    expect(await tab.call('Announce', announcement('a1', 'tab-1'))).toEqual({ epoch: 1 });
    expect(await tab.call('Announce', announcement('a1', 'tab-1'))).toEqual({ epoch: 1 });
    expect(watcher.received('AgentAnnouncement').map((a) => [a.id, a.ownerId, a.epoch])).toEqual([
      ['a1', 'tab-1', 1],
      ['a1', 'tab-1', 1],
    ]);
    expect(watcher.received('OwnershipChanged')).toEqual([]);
    const record = await hub.cam.store.getAgent('a1');
    expect(record).toMatchObject({ ownerId: 'tab-1', connectionId: tab.connectionId, epoch: 1, stateAt: hub.clock.now() });
  });

  it("refuses another owner's announce, state and removal, and leaves the registry as it was", async () => {
    hub = CamTestHub.create();
    const owner = await hub.connect('tab-1');
    const other = await hub.connect('tab-2');
    const watcher = await hub.connect('watcher', 'external');
    await owner.call('Announce', announcement('a1', 'tab-1'));
    await watcher.call('Subscribe', { topics: ['AgentAnnouncement', 'AgentState', 'AgentRemoved'] });
    const before = await hub.cam.store.getAgent('a1');

    await expect(other.call('Announce', announcement('a1', 'tab-2'))).rejects.toThrow("AgentAnnouncement: id: agent 'a1' is already owned by 'tab-1'");
    await expect(other.call('Announce', announcement('a2', 'tab-1'))).rejects.toThrow(/ownerId: 'tab-1' is not the caller's ownerId 'tab-2'/);
    await expect(other.call('PublishState', state('a1', 5))).rejects.toThrow("AgentState: id: agent 'a1' is owned by 'tab-1', not by 'tab-2'");
    await expect(other.call('PublishStates', { states: [state('a1', 6)] })).rejects.toThrow(/AgentStateBatch: states\.0\.id: agent 'a1' is owned by 'tab-1'/);
    await expect(other.call('RemoveAgent', { id: 'a1', reason: 'owner-left' })).rejects.toThrow(/owned by 'tab-1'/);

    expect(await hub.cam.store.getAgent('a1')).toEqual(before);
    expect(await hub.cam.store.getAgent('a2')).toBeUndefined();
    expect(watcher.raw.received).toEqual([]);
    const text = await hub.metrics.registry.getSingleMetricAsString('cam_rejected_messages_total');
    expect(text).toMatch(/reason="conflict"} 1$/m);
  });

  it('a reclaim from a new connection raises the epoch; the old connection and the old epoch are refused', async () => {
    hub = CamTestHub.create();
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['OwnershipChanged', 'AgentState'] });
    const first = await hub.connect('tab-1');
    await first.call('Announce', announcement('a1', 'tab-1'));
    const second = await hub.connect('tab-1');
    expect(await second.call('Announce', announcement('a1', 'tab-1'))).toEqual({ epoch: 2 });
    expect(watcher.received('OwnershipChanged')).toEqual([{ id: 'a1', ownerId: 'tab-1', ownerKind: 'tab', epoch: 2, reason: 'reclaimed' }]);
    const before = await hub.cam.store.getAgent('a1');

    await expect(first.call('PublishState', state('a1', 1))).rejects.toThrow(/held by another connection of 'tab-1'/);
    await expect(second.call('PublishState', state('a1', 2, { epoch: 1 }))).rejects.toThrow(
      "AgentState: epoch: 1 is not the current ownership epoch 2 of agent 'a1'",
    );
    expect(await hub.cam.store.getAgent('a1')).toEqual(before);
    expect(watcher.received('AgentState')).toEqual([]);

    hub.clock.advance(50);
    await second.call('PublishState', state('a1', 3, { epoch: 2 }));
    expect(watcher.received('AgentState').map((s) => s.seq)).toEqual([3]);
    expect(await hub.cam.store.getAgent('a1')).toMatchObject({ state: { seq: 3 }, stateAt: hub.clock.now() });
  });

  it('an operator may remove any agent; without hand-over an owner that leaves takes its agents along', async () => {
    hub = CamTestHub.create();
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['AgentRemoved'] });
    const tab = await hub.connect('tab-1');
    await tab.call('Announce', announcement('a1', 'tab-1'));
    await tab.call('Announce', announcement('a2', 'tab-1'));
    await watcher.call('RemoveAgent', { id: 'a1', reason: 'operator' });
    tab.drop();
    await hub.settle();
    expect(watcher.received('AgentRemoved')).toEqual([
      { id: 'a1', reason: 'operator', by: 'watcher' },
      { id: 'a2', reason: 'owner-left' },
    ]);
    expect((await hub.cam.store.contents()).agents).toEqual([]);
  });
});

describe('OwnershipService alone', () => {
  const session = (connectionId: string, ownerId: string, ownerKind: Session['ownerKind'] = 'tab'): Session => ({
    connectionId,
    ownerId,
    ownerKind,
    protocol: 'json',
    since: 0,
  });

  function setup(policy?: HandoverPolicy) {
    const store = new MemoryWorldStore(DEFAULT_WORLD, new ManualClock());
    const fanout = new RecordingFanout();
    const changes: OwnershipChanged[] = [];
    const ownership = new OwnershipService(store, fanout, policy, { changed: (e) => changes.push(e) });
    return { store, fanout, changes, ownership };
  }

  it('announce publishes the announcement; transfer raises the epoch and reports the previous owner', async () => {
    const { store, fanout, changes, ownership } = setup();
    expect(await ownership.announce(session('c1', 'tab-1'), announcement('a1', 'tab-1'))).toBe(1);
    expect(fanout.events('AgentAnnouncement').map((a) => a.epoch)).toEqual([1]);
    const moved = await ownership.transfer('a1', { ownerId: 'w1', ownerKind: 'worker', connectionId: 'cw' }, 'owner-left');
    expect(moved).toMatchObject({ ownerId: 'w1', epoch: 2, announcement: { ownerId: 'w1', ownerKind: 'worker', epoch: 2 } });
    const expected = { id: 'a1', ownerId: 'w1', ownerKind: 'worker', epoch: 2, reason: 'owner-left', previousOwnerId: 'tab-1' };
    expect(fanout.events('OwnershipChanged')).toEqual([expected]);
    expect(changes).toEqual([expected]);
    expect(await store.agentsOfConnection('c1')).toEqual([]);
    expect(await ownership.transfer('nobody', { ownerId: 'w1', ownerKind: 'worker', connectionId: 'cw' }, 'owner-left')).toBeUndefined();
    expect(changes).toHaveLength(1);
  });

  it("a conflicting announce throws and changes nothing", async () => {
    const { store, fanout, ownership } = setup();
    await ownership.announce(session('c1', 'tab-1'), announcement('a1', 'tab-1'));
    const before = await store.getAgent('a1');
    await expect(ownership.announce(session('c2', 'tab-2'), announcement('a1', 'tab-2'))).rejects.toMatchObject({ reason: 'conflict' });
    expect(await store.getAgent('a1')).toBe(before);
    expect(fanout.deliveries).toHaveLength(1);
  });

  it('release needs a policy that takes agents, and only the caller connection’s own', async () => {
    const released: string[][] = [];
    const { ownership } = setup();
    await ownership.announce(session('c1', 'tab-1'), announcement('a1', 'tab-1'));
    await expect(ownership.release(session('c1', 'tab-1'), ['a1'])).rejects.toThrow(/no worker hand-over/);
    ownership.setPolicy({ ownerGone: async () => {}, released: async (_s, agents) => void released.push(agents.map((a) => a.announcement.id)) });
    await expect(ownership.release(session('c2', 'tab-1'), ['a1'])).rejects.toMatchObject({ reason: 'not-owner' });
    await expect(ownership.release(session('c1', 'tab-1'), ['a1', 'zz'])).rejects.toThrow("ReleaseAgents: ids.1: no agent 'zz'");
    await ownership.release(session('c1', 'tab-1'), ['a1']);
    expect(released).toEqual([['a1']]);
  });

  it('connectionClosed hands the policy the agents of that connection with clean and cause; none, no call', async () => {
    const gone: OwnerGone[] = [];
    const { ownership } = setup({ ownerGone: async (e) => void gone.push(e) });
    await ownership.announce(session('c1', 'tab-1'), announcement('a1', 'tab-1'));
    await ownership.connectionClosed(session('c9', 'tab-9'), true);
    await ownership.connectionClosed(session('c1', 'tab-1'), false, 'The transport closed unexpectedly.');
    expect(gone).toHaveLength(1);
    expect(gone[0]).toMatchObject({ clean: false, cause: 'The transport closed unexpectedly.', session: { connectionId: 'c1' } });
    expect(gone[0].agents.map((a) => a.announcement.id)).toEqual(['a1']);
  });

  it('remove tells subscribers once and reports a missing agent', async () => {
    const { fanout, ownership } = setup();
    await ownership.announce(session('c1', 'tab-1'), announcement('a1', 'tab-1'));
    expect(await ownership.remove('a1', 'operator', 'op')).toBe(true);
    expect(await ownership.remove('a1', 'operator', 'op')).toBe(false);
    expect(fanout.events('AgentRemoved')).toEqual([{ id: 'a1', reason: 'operator', by: 'op' }]);
  });
});
