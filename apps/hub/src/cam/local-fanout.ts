import { TOPICS, type AgentState, type ClientMethodArg, type ClientMethodName, type Subscription, type TopicName, type TopicPayload } from '@cam/protocol';
import type { ClientProxy, HubContext } from '../signalr/types';
import type { CamMetrics } from '../metrics';
import { sendClientMethod } from './client-methods';
import type { EventOptions, EventTopic, Fanout } from './fanout';
import { SubscriptionTable } from './subscriptions';

// Fan-out to the subscribers of this process through the SignalR hub context. The SignalR layer
// serializes a message once per hub protocol and queues it per receiver; coalesce keys let a newer
// state replace a queued older one. Subscribers of a topic for every agent are also kept in a
// SignalR group per topic, the cheapest target for a send; narrowed ones are addressed by id.
// States never go back to the connection that published them (a group send with an exclusion).

const groupOf = (topic: TopicName) => `cam:${topic}`;

export class LocalFanout implements Fanout {
  readonly table = new SubscriptionTable();
  /** connectionId -> topics whose group it is in. */
  private readonly joined = new Map<string, Set<TopicName>>();

  constructor(
    private readonly hub: () => HubContext,
    private readonly metrics: CamMetrics,
  ) {}

  subscribe(connectionId: string, subscription: Subscription): void {
    this.table.add(connectionId, subscription);
    this.syncGroups(connectionId);
  }

  unsubscribe(connectionId: string, subscription: Subscription): void {
    this.table.remove(connectionId, subscription);
    this.syncGroups(connectionId);
  }

  dropConnection(connectionId: string): void {
    this.table.drop(connectionId);
    // The SignalR layer already took a closed connection out of its groups.
    this.joined.delete(connectionId);
  }

  publishEvent<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options: EventOptions = {}): void {
    const { agentId, except } = options;
    // One Outbound for every receiver: the message is serialized once per protocol.
    let ids: string[] = [...this.table.everyone(topic)];
    if (agentId !== undefined) {
      const some = this.table.onlyAgent(topic, agentId);
      if (some) for (const id of some) ids.push(id);
    }
    if (except !== undefined) ids = ids.filter((id) => id !== except);
    if (ids.length === 0) return;
    sendClientMethod(this.hub().clients.clients(ids), topic, payload as ClientMethodArg<T>);
    this.metrics.out(topic, ids.length);
  }

  publishStates(states: readonly AgentState[], sender: string): void {
    if (states.length === 0) return;
    this.single(states, sender);
    this.batched(states, sender);
  }

  sendTo<M extends ClientMethodName>(connectionId: string, method: M, payload: ClientMethodArg<M>): void {
    sendClientMethod(this.hub().clients.client(connectionId), method, payload);
    if (isTopic(method)) this.metrics.out(method, 1);
  }

  /** One AgentState per agent, coalesced per agent, to everyone subscribed but the sender. */
  private single(states: readonly AgentState[], sender: string): void {
    const everyone = this.table.everyone('AgentState');
    const perAgent = this.table.hasPerAgent('AgentState');
    if (everyone.length === 0 && !perAgent) return;
    // The sender's own subscription, if any, is left out of the count and the group send.
    const receivers = everyone.length - (this.table.getsAll('AgentState', sender) ? 1 : 0);
    const group = receivers > 0 ? this.groupProxyExcept('AgentState', sender) : undefined;
    const clients = this.hub().clients;
    let delivered = 0;
    for (const state of states) {
      const options = { coalesceKey: `AgentState:${state.id}` };
      if (group) {
        sendClientMethod(group, 'AgentState', state, options);
        delivered += receivers;
      }
      if (perAgent) {
        const some = this.table.onlyAgent('AgentState', state.id);
        if (some && some.size > 0) {
          const ids = without(some, sender);
          if (ids.length > 0) {
            sendClientMethod(clients.clients(ids), 'AgentState', state, options);
            delivered += ids.length;
          }
        }
      }
    }
    this.metrics.out('AgentState', delivered);
  }

  /** One AgentStateBatch per publisher batch, not to the publisher; a newer batch of the same shape replaces a queued one. */
  private batched(states: readonly AgentState[], sender: string): void {
    const receivers = this.table.everyone('AgentStateBatch').length - (this.table.getsAll('AgentStateBatch', sender) ? 1 : 0);
    const key = `AgentStateBatch:${sender}:${states[0].id}:${states.length}`;
    let messages = 0;
    if (receivers > 0) {
      sendClientMethod(this.groupProxyExcept('AgentStateBatch', sender), 'AgentStateBatch', { states: states as AgentState[] }, { coalesceKey: key });
      messages += receivers;
    }
    if (this.table.hasPerAgent('AgentStateBatch')) {
      const perConnection = new Map<string, AgentState[]>();
      for (const state of states) {
        const some = this.table.onlyAgent('AgentStateBatch', state.id);
        if (!some) continue;
        for (const id of some) {
          if (id === sender) continue;
          let list = perConnection.get(id);
          if (!list) perConnection.set(id, (list = []));
          list.push(state);
        }
      }
      const clients = this.hub().clients;
      for (const [connectionId, list] of perConnection) {
        sendClientMethod(clients.client(connectionId), 'AgentStateBatch', { states: list }, { coalesceKey: key });
        messages++;
      }
    }
    this.metrics.out('AgentStateBatch', messages);
  }

  /** The group of a topic without one connection: the SignalR layer skips it while it walks the group. */
  private groupProxyExcept(topic: TopicName, connectionId: string): ClientProxy {
    return this.hub().clients.groupExcept(groupOf(topic), [connectionId]);
  }

  /** Puts the connection in the group of each topic it gets for every agent, and out of the others. */
  private syncGroups(connectionId: string): void {
    const want = new Set<TopicName>();
    for (const [topic, filter] of this.table.topicsOf(connectionId)) if (filter === 'all') want.add(topic);
    const have = this.joined.get(connectionId) ?? new Set<TopicName>();
    const groups = this.hub().groups;
    for (const topic of want) if (!have.has(topic)) groups.add(connectionId, groupOf(topic));
    for (const topic of have) if (!want.has(topic)) groups.remove(connectionId, groupOf(topic));
    if (want.size > 0) this.joined.set(connectionId, want);
    else this.joined.delete(connectionId);
  }
}

/** Topics are counted in cam_messages_out_total; the other client methods (AdoptAgents, ...) are not. */
function isTopic(method: ClientMethodName): method is TopicName {
  return Object.hasOwn(TOPICS, method);
}

/** The connections of `ids` but one. */
function without(ids: ReadonlySet<string>, excluded: string): string[] {
  const out: string[] = [];
  for (const id of ids) if (id !== excluded) out.push(id);
  return out;
}
