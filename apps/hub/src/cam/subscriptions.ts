import type { Subscription, TopicName } from '@cam/protocol';

// Who wants what, per connection of this process. Agent topics can be narrowed to some agents;
// states go out either one AgentState per agent or as AgentStateBatch (subscribers with
// `batched: true`, or to the AgentStateBatch topic).

/** Topics whose messages concern one agent, so `agentIds` narrows them. */
export const AGENT_TOPICS: ReadonlySet<TopicName> = new Set<TopicName>([
  'AgentAnnouncement',
  'AgentState',
  'AgentStateBatch',
  'AgentStateFrame',
  'AgentCommand',
  'AgentRemoved',
  'OwnershipChanged',
]);

type Filter = 'all' | Set<string>;

export class SubscriptionTable {
  /** connectionId -> topic -> filter. */
  private readonly byConnection = new Map<string, Map<TopicName, Filter>>();
  /** topic -> connections subscribed for every agent (or topic without agents). */
  private readonly everyAgent = new Map<TopicName, Set<string>>();
  /** topic -> agentId -> connections subscribed to that agent only. */
  private readonly someAgents = new Map<TopicName, Map<string, Set<string>>>();
  /** Cached arrays of `everyAgent`, rebuilt after a change. */
  private readonly everyAgentList = new Map<TopicName, string[]>();

  /** Adds a subscription (merged with earlier ones of the connection). */
  add(connectionId: string, subscription: Subscription): void {
    let topics = this.byConnection.get(connectionId);
    if (!topics) this.byConnection.set(connectionId, (topics = new Map()));
    for (const topic of deliveryTopics(subscription)) {
      const current = topics.get(topic);
      if (current === 'all') continue;
      if (!subscription.agentIds || !AGENT_TOPICS.has(topic)) {
        if (current) for (const id of current) this.unindexAgent(topic, id, connectionId);
        topics.set(topic, 'all');
        this.indexAll(topic, connectionId);
        continue;
      }
      const ids = current ?? new Set<string>();
      topics.set(topic, ids);
      for (const id of subscription.agentIds) {
        if (ids.has(id)) continue;
        ids.add(id);
        this.indexAgent(topic, id, connectionId);
      }
    }
  }

  /**
   * Removes topics, or with `agentIds` only those agents from a per-agent subscription
   * (a subscription to every agent stays: remove the topic to end it).
   */
  remove(connectionId: string, subscription: Subscription): void {
    const topics = this.byConnection.get(connectionId);
    if (!topics) return;
    for (const topic of deliveryTopics(subscription)) {
      const current = topics.get(topic);
      if (!current) continue;
      if (subscription.agentIds && AGENT_TOPICS.has(topic)) {
        if (current === 'all') continue;
        for (const id of subscription.agentIds) {
          if (current.delete(id)) this.unindexAgent(topic, id, connectionId);
        }
        if (current.size === 0) topics.delete(topic);
        continue;
      }
      this.dropTopic(topic, current, connectionId);
      topics.delete(topic);
    }
    if (topics.size === 0) this.byConnection.delete(connectionId);
  }

  drop(connectionId: string): void {
    const topics = this.byConnection.get(connectionId);
    if (!topics) return;
    for (const [topic, filter] of topics) this.dropTopic(topic, filter, connectionId);
    this.byConnection.delete(connectionId);
  }

  /** Connections that get `topic` for every agent. The array is shared: do not change it. */
  everyone(topic: TopicName): readonly string[] {
    let list = this.everyAgentList.get(topic);
    if (!list) {
      list = [...(this.everyAgent.get(topic) ?? [])];
      this.everyAgentList.set(topic, list);
    }
    return list;
  }

  /** Connections that get `topic` for this agent only (disjoint from `everyone`). */
  onlyAgent(topic: TopicName, agentId: string): ReadonlySet<string> | undefined {
    return this.someAgents.get(topic)?.get(agentId);
  }

  /** True when `connectionId` gets `topic` for every agent. */
  getsAll(topic: TopicName, connectionId: string): boolean {
    return this.everyAgent.get(topic)?.has(connectionId) ?? false;
  }

  /** True when some connection narrowed `topic` to some agents. */
  hasPerAgent(topic: TopicName): boolean {
    const map = this.someAgents.get(topic);
    return map !== undefined && map.size > 0;
  }

  /** How many connections get `topic` about `agentId`. */
  count(topic: TopicName, agentId?: string): number {
    const all = this.everyAgent.get(topic)?.size ?? 0;
    return agentId === undefined ? all : all + (this.onlyAgent(topic, agentId)?.size ?? 0);
  }

  /** The topics of one connection, for diagnostics and tests. */
  topicsOf(connectionId: string): Map<TopicName, 'all' | string[]> {
    const out = new Map<TopicName, 'all' | string[]>();
    for (const [topic, filter] of this.byConnection.get(connectionId) ?? []) {
      out.set(topic, filter === 'all' ? 'all' : [...filter]);
    }
    return out;
  }

  private dropTopic(topic: TopicName, filter: Filter, connectionId: string): void {
    if (filter === 'all') {
      this.everyAgent.get(topic)?.delete(connectionId);
      this.everyAgentList.delete(topic);
    } else {
      for (const id of filter) this.unindexAgent(topic, id, connectionId);
    }
  }

  private indexAll(topic: TopicName, connectionId: string): void {
    let set = this.everyAgent.get(topic);
    if (!set) this.everyAgent.set(topic, (set = new Set()));
    set.add(connectionId);
    this.everyAgentList.delete(topic);
  }

  private indexAgent(topic: TopicName, agentId: string, connectionId: string): void {
    let byAgent = this.someAgents.get(topic);
    if (!byAgent) this.someAgents.set(topic, (byAgent = new Map()));
    let set = byAgent.get(agentId);
    if (!set) byAgent.set(agentId, (set = new Set()));
    set.add(connectionId);
  }

  private unindexAgent(topic: TopicName, agentId: string, connectionId: string): void {
    const byAgent = this.someAgents.get(topic);
    const set = byAgent?.get(agentId);
    if (!set) return;
    set.delete(connectionId);
    if (set.size === 0) byAgent!.delete(agentId);
  }
}

/**
 * The topics a subscription delivers: compact state subscribers get AgentStateFrame instead of
 * AgentState, batched ones AgentStateBatch.
 */
export function deliveryTopics(subscription: Subscription): TopicName[] {
  const out = new Set<TopicName>();
  const states: TopicName = subscription.encoding === 'compact' ? 'AgentStateFrame' : subscription.batched ? 'AgentStateBatch' : 'AgentState';
  for (const topic of subscription.topics) out.add(topic === 'AgentState' ? states : topic);
  return [...out];
}
