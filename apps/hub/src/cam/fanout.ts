import type { AgentState, Subscription, TopicName, TopicPayload } from '@cam/protocol';

// Delivery to subscribers behind an interface. The local implementation serves the connections of
// this process; a shared one (Redis pub/sub) publishes to every hub process, each of which delivers
// to its own subscribers, so nothing here may assume all connections live in one process.

/** Topics delivered reliably and in order (everything but states). */
export type EventTopic = Exclude<TopicName, 'AgentState' | 'AgentStateBatch'>;

export interface EventOptions {
  /** The agent the event concerns, for subscribers narrowed to some agents. */
  agentId?: string;
  /** A connection that must not get it (it was told directly). */
  except?: string;
}

export interface Fanout {
  subscribe(connectionId: string, subscription: Subscription): void;
  unsubscribe(connectionId: string, subscription: Subscription): void;
  /** Forgets a connection's subscriptions (it closed). */
  dropConnection(connectionId: string): void;
  /** Delivers an event to its subscribers, reliably and in order per sender. */
  publishEvent<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options?: EventOptions): void;
  /**
   * Delivers states: the newest per agent replaces a queued older one for a receiver that fell behind.
   * `sourceKey` names the publisher, so its batches replace each other the same way.
   */
  publishStates(states: readonly AgentState[], sourceKey: string): void;
  /** Delivers to one connection, wherever it lives (commands to an agent's owner). */
  sendTo<T extends TopicName>(connectionId: string, topic: T, payload: TopicPayload<T>): void;
}
