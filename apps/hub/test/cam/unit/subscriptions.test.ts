// Subscriptions on the in-memory pair: topics, the agentIds filter, batched states, the snapshot
// against live messages, unsubscribe, coalescing for a slow receiver; then the SubscriptionTable alone.
import { afterEach, describe, expect, it } from 'vitest';
import type { NoFlyZone } from '@cam/protocol';
import { SubscriptionTable } from '../../../src/cam/subscriptions';
import { CamTestHub, announcement, state, type CamTestClient } from './support/cam-hub';

let hub: CamTestHub;
afterEach(async () => {
  await hub?.close();
});

const zone: NoFlyZone = {
  id: 'z1',
  reason: 'sar',
  active: true,
  area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 200 },
  floor: 0,
  ceiling: 500,
};

async function publisher(ids: string[]): Promise<CamTestClient> {
  const tab = await hub.connect('tab-1');
  for (const id of ids) await tab.call('Announce', announcement(id, 'tab-1'));
  return tab;
}

describe('subscriptions over the pair', () => {
  it('a subscriber gets the topics it asked for and nothing else', async () => {
    hub = CamTestHub.create();
    const tab = await publisher(['a1']);
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['AgentRemoved', 'NoFlyZone'] });
    await tab.call('PublishState', state('a1', 1));
    await tab.call('Announce', announcement('a2', 'tab-1'));
    await watcher.call('PublishNoFlyZone', zone);
    await tab.call('RemoveAgent', { id: 'a1', reason: 'removed' });
    expect(watcher.order()).toEqual(['NoFlyZone', 'AgentRemoved']);
    expect(watcher.received('AgentRemoved')).toEqual([{ id: 'a1', reason: 'removed', by: 'tab-1' }]);
    expect(watcher.received('NoFlyZone')).toEqual([{ ...zone, issuedBy: watcher.ownerId }]);
  });

  it('agentIds narrows agent topics and the snapshot, not the others', async () => {
    hub = CamTestHub.create();
    const tab = await publisher(['a1', 'a2']);
    const watcher = await hub.connect('watcher', 'external');
    const snapshot = await watcher.call('Subscribe', { topics: ['AgentState', 'AgentRemoved', 'NoFlyZone'], agentIds: ['a2'] });
    expect(snapshot.agents.map((a) => a.announcement.id)).toEqual(['a2']);
    await tab.call('PublishStates', { states: [state('a1', 1), state('a2', 1)] });
    await watcher.call('PublishNoFlyZone', zone);
    await tab.call('RemoveAgent', { id: 'a1', reason: 'removed' });
    await tab.call('RemoveAgent', { id: 'a2', reason: 'removed' });
    expect(watcher.received('AgentState').map((s) => s.id)).toEqual(['a2']);
    expect(watcher.received('AgentRemoved').map((r) => r.id)).toEqual(['a2']);
    expect(watcher.received('NoFlyZone')).toHaveLength(1);
  });

  it('batched subscribers get one AgentStateBatch per publish (narrowed to their agents); the others one AgentState per agent', async () => {
    hub = CamTestHub.create();
    const tab = await publisher(['a1', 'a2', 'a3']);
    const batched = await hub.connect('batched', 'external');
    const narrow = await hub.connect('narrow', 'external');
    const single = await hub.connect('single', 'external');
    await batched.call('Subscribe', { topics: ['AgentState'], batched: true });
    await narrow.call('Subscribe', { topics: ['AgentState'], batched: true, agentIds: ['a1', 'a3'] });
    await single.call('Subscribe', { topics: ['AgentState'] });
    await tab.call('PublishStates', { states: [state('a1', 1), state('a2', 1), state('a3', 1)] });
    expect(batched.order()).toEqual(['AgentStateBatch']);
    expect(batched.received('AgentStateBatch')[0].states.map((s) => s.id)).toEqual(['a1', 'a2', 'a3']);
    expect(narrow.received('AgentStateBatch').map((b) => b.states.map((s) => s.id))).toEqual([['a1', 'a3']]);
    expect(single.order()).toEqual(['AgentState', 'AgentState', 'AgentState']);
  });

  it('what happened before Subscribe is in the snapshot and not sent again; what follows arrives live', async () => {
    hub = CamTestHub.create();
    const tab = await publisher(['a1']);
    await tab.call('PublishState', state('a1', 4));
    hub.clock.advance(500);
    const watcher = await hub.connect('watcher', 'external');
    const snapshot = await watcher.call('Subscribe', { topics: ['AgentAnnouncement', 'AgentState'] });
    expect(snapshot.hubTime).toBe(hub.clock.now());
    expect(snapshot.agents).toEqual([
      expect.objectContaining({ state: expect.objectContaining({ seq: 4 }), epoch: 1, receivedAt: hub.clock.now() - 500 }),
    ]);
    expect(watcher.raw.received).toEqual([]);
    await tab.call('PublishState', state('a1', 5));
    expect(watcher.received('AgentState').map((s) => s.seq)).toEqual([5]);
  });

  for (const first of ['subscriber', 'announcer'] as const) {
    it(`an announce racing a Subscribe (${first} delivered first) is in the snapshot or arrives live, never lost`, async () => {
      hub = CamTestHub.create();
      const tab = await hub.connect('tab-1');
      const watcher = await hub.connect('watcher', 'external');
      const subscribed = watcher.invoke('Subscribe', { topics: ['AgentAnnouncement'] });
      const announced = tab.invoke('Announce', announcement('a1', 'tab-1'));
      const order = first === 'subscriber' ? [watcher, tab] : [tab, watcher];
      for (const client of order) client.link.deliverToServer();
      await hub.settle();
      const snapshot = await subscribed;
      await announced;
      const inSnapshot = snapshot.agents.some((a) => a.announcement.id === 'a1');
      const live = watcher.received('AgentAnnouncement').some((a) => a.id === 'a1');
      expect(inSnapshot || live).toBe(true);
    });
  }

  it('Unsubscribe ends a topic, or only some agents of a narrowed one; agentIds do not end an every-agent subscription', async () => {
    hub = CamTestHub.create();
    const tab = await publisher(['a1', 'a2']);
    const narrow = await hub.connect('narrow', 'external');
    const all = await hub.connect('all', 'external');
    await narrow.call('Subscribe', { topics: ['AgentState'], agentIds: ['a1', 'a2'] });
    await all.call('Subscribe', { topics: ['AgentState', 'AgentRemoved'] });
    await narrow.call('Unsubscribe', { topics: ['AgentState'], agentIds: ['a1'] });
    await all.call('Unsubscribe', { topics: ['AgentState'], agentIds: ['a1'] });
    await tab.call('PublishStates', { states: [state('a1', 1), state('a2', 1)] });
    expect(narrow.received('AgentState').map((s) => s.id)).toEqual(['a2']);
    expect(all.received('AgentState').map((s) => s.id)).toEqual(['a1', 'a2']);

    await all.call('Unsubscribe', { topics: ['AgentState'] });
    await narrow.call('Unsubscribe', { topics: ['AgentState'] });
    await tab.call('PublishState', state('a1', 2));
    await tab.call('RemoveAgent', { id: 'a2', reason: 'removed' });
    expect(narrow.received('AgentState')).toHaveLength(1);
    expect(all.order()).toEqual(['AgentState', 'AgentState', 'AgentRemoved']);
  });

  it('a slow receiver gets the newest state per agent, not a backlog, and events in full and in order', async () => {
    hub = CamTestHub.create();
    const tab = await publisher(['a1', 'a2']);
    const slow = await hub.connect('slow', 'external');
    await slow.call('Subscribe', { topics: ['AgentState', 'NoFlyZone'] });
    slow.link.block();
    for (let seq = 1; seq <= 5; seq++) await tab.call('PublishStates', { states: [state('a1', seq), state('a2', seq)] });
    const published = slow.invoke('PublishNoFlyZone', zone); // its answer waits behind the block too
    await hub.settle();
    slow.link.unblock();
    await hub.settle();
    await published;
    expect(slow.received('AgentState').map((s) => `${s.id}:${s.seq}`)).toEqual(['a1:5', 'a2:5']);
    expect(slow.received('NoFlyZone')).toEqual([{ ...zone, issuedBy: slow.ownerId }]);
  });
});

describe('SubscriptionTable alone', () => {
  it('merges subscriptions per connection, narrows agent topics only, and forgets a dropped connection', () => {
    const table = new SubscriptionTable();
    table.add('c1', { topics: ['AgentState', 'NoFlyZone'], agentIds: ['a1'] });
    table.add('c1', { topics: ['AgentState'], agentIds: ['a2'] });
    table.add('c2', { topics: ['AgentState'], batched: true });
    expect(Object.fromEntries(table.topicsOf('c1'))).toEqual({ AgentState: ['a1', 'a2'], NoFlyZone: 'all' });
    expect(Object.fromEntries(table.topicsOf('c2'))).toEqual({ AgentStateBatch: 'all' });
    expect(table.count('AgentState', 'a1')).toBe(1);
    expect(table.everyone('NoFlyZone')).toEqual(['c1']);
    // Widening to every agent replaces the narrowed list.
    table.add('c1', { topics: ['AgentState'] });
    expect(table.topicsOf('c1').get('AgentState')).toBe('all');
    expect(table.onlyAgent('AgentState', 'a1')).toBeUndefined();
    table.drop('c1');
    expect(table.topicsOf('c1').size).toBe(0);
    expect(table.everyone('AgentState')).toEqual([]);
    expect(table.everyone('AgentStateBatch')).toEqual(['c2']);
  });
});
