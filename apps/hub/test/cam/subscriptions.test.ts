import { describe, expect, it } from 'vitest';
import { SubscriptionTable, deliveryTopics } from '../../src/cam/subscriptions';

// The subscription table alone: merging, narrowing to agents, removal, and the disjoint indexes
// the fan-out relies on (a connection is never both in `everyone` and in `onlyAgent` of a topic).

describe('SubscriptionTable', () => {
  it('merges topics and agent filters; a subscription to every agent absorbs a narrowed one', () => {
    const t = new SubscriptionTable();
    t.add('c1', { topics: ['AgentState'], agentIds: ['a', 'b'] });
    expect(t.everyone('AgentState')).toEqual([]);
    expect([...t.onlyAgent('AgentState', 'a')!]).toEqual(['c1']);
    t.add('c1', { topics: ['AgentState'], agentIds: ['c'] });
    expect(t.topicsOf('c1').get('AgentState')).toEqual(['a', 'b', 'c']);
    t.add('c1', { topics: ['AgentState'] });
    expect(t.everyone('AgentState')).toEqual(['c1']);
    expect(t.onlyAgent('AgentState', 'a')).toBeUndefined();
    expect(t.count('AgentState', 'a')).toBe(1);
    // Narrowing after "every agent" keeps every agent.
    t.add('c1', { topics: ['AgentState'], agentIds: ['z'] });
    expect(t.topicsOf('c1').get('AgentState')).toBe('all');
  });

  it('ignores agentIds for world topics and maps batched states to AgentStateBatch', () => {
    const t = new SubscriptionTable();
    t.add('c1', { topics: ['NoFlyZone', 'AgentState'], agentIds: ['a'], batched: true });
    expect(t.everyone('NoFlyZone')).toEqual(['c1']);
    expect(t.everyone('AgentState')).toEqual([]);
    expect([...t.onlyAgent('AgentStateBatch', 'a')!]).toEqual(['c1']);
    expect(deliveryTopics({ topics: ['AgentState', 'AgentStateBatch'], batched: true })).toEqual(['AgentStateBatch']);
  });

  it('removes agents, topics and whole connections; cached lists are rebuilt', () => {
    const t = new SubscriptionTable();
    t.add('c1', { topics: ['AgentState'], agentIds: ['a', 'b'] });
    t.add('c2', { topics: ['AgentState', 'AgentRemoved'] });
    const before = t.everyone('AgentState');
    expect(before).toEqual(['c2']);
    t.remove('c1', { topics: ['AgentState'], agentIds: ['a'] });
    expect(t.onlyAgent('AgentState', 'a')).toBeUndefined();
    expect([...t.onlyAgent('AgentState', 'b')!]).toEqual(['c1']);
    t.remove('c1', { topics: ['AgentState'], agentIds: ['b'] });
    expect(t.topicsOf('c1').size).toBe(0);
    expect(t.hasPerAgent('AgentState')).toBe(false);
    t.remove('c2', { topics: ['AgentState'] });
    expect(t.everyone('AgentState')).toEqual([]);
    expect(t.everyone('AgentRemoved')).toEqual(['c2']);
    t.drop('c2');
    expect(t.everyone('AgentRemoved')).toEqual([]);
    expect(before).toEqual(['c2']); // the array handed out earlier was not changed in place
  });
});
