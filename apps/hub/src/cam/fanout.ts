import type { AgentState, ClientMethodArg, ClientMethodName, Region, Subscription, TopicName, TopicPayload } from '@cam/protocol';

// Delivery to subscribers behind an interface. The local implementation serves the connections of
// this process; a shared one (Redis pub/sub) publishes to every hub process, each of which delivers
// to its own subscribers, so nothing here may assume all connections live in one process.

/** Topics delivered reliably and in order (everything but states). */
export type EventTopic = Exclude<TopicName, 'AgentState' | 'AgentStateBatch' | 'AgentStateFrame'>;

export interface EventOptions {
  /** The agent the event concerns, for subscribers narrowed to some agents. */
  agentId?: string;
  /** A connection that must not get it (it was told directly). */
  except?: string;
}

export interface Fanout {
  subscribe(connectionId: string, subscription: Subscription): void;
  unsubscribe(connectionId: string, subscription: Subscription): void;
  /**
   * Moves the region of a connection's state subscription (null: the whole world); the connection
   * gets the latest states of the agents that came into view before this returns. Throws a CamError
   * when the connection has no state subscription or the region is too large.
   */
  updateRegion(connectionId: string, region: Region | null): void;
  /** Forgets a connection's subscriptions (it closed). */
  dropConnection(connectionId: string): void;
  /** Delivers an event to its subscribers, reliably and in order per sender. */
  publishEvent<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options?: EventOptions): void;
  /**
   * Delivers states to their subscribers except the publisher's own connection `sender` (it has them:
   * no echo). The newest state per agent replaces a queued older one for a receiver that fell behind;
   * `sender` also keys the publisher's batches, so they replace each other the same way.
   */
  publishStates(states: readonly AgentState[], sender: string): void;
  /** Calls a client method (a topic, AdoptAgents, ...) on one connection, wherever it lives. */
  sendTo<M extends ClientMethodName>(connectionId: string, method: M, payload: ClientMethodArg<M>): void;
}
