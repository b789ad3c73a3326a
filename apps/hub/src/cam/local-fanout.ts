import type { AgentState, Subscription, TopicName, TopicPayload } from '@cam/protocol';
import type { ClientProxy, HubContext } from '../signalr/types';
import type { CamMetrics } from '../metrics';
import type { EventOptions, EventTopic, Fanout } from './fanout';
import { SubscriptionTable } from './subscriptions';

// Fan-out to the subscribers of this process through the SignalR hub context. The SignalR layer
// serializes a message once per hub protocol and queues it per receiver; coalesce keys let a newer
// state replace a queued older one. Subscribers of a topic for every agent are also kept in a
// SignalR group per topic, the cheapest target for a send; narrowed ones are addressed by id.

const groupOf = (topic: TopicName) => `cam:${topic}`;

export class LocalFanout implements Fanout {
  readonly table = new SubscriptionTable();
  private readonly proxies = new Map<TopicName, ClientProxy>();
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
    this.hub().clients.clients(ids).send(topic, [payload]);
    this.metrics.out(topic, ids.length);
  }

  publishStates(states: readonly AgentState[], sourceKey: string): void {
    if (states.length === 0) return;
    this.single(states);
    this.batched(states, sourceKey);
  }

  sendTo<T extends TopicName>(connectionId: string, topic: T, payload: TopicPayload<T>): void {
    this.hub().clients.client(connectionId).send(topic, [payload]);
    this.metrics.out(topic, 1);
  }

  /** One AgentState per agent, coalesced per agent. */
  private single(states: readonly AgentState[]): void {
    const everyone = this.table.everyone('AgentState').length;
    const perAgent = this.table.hasPerAgent('AgentState');
    if (everyone === 0 && !perAgent) return;
    const group = this.groupProxy('AgentState');
    const clients = this.hub().clients;
    let delivered = 0;
    for (const state of states) {
      const options = { coalesceKey: `AgentState:${state.id}` };
      const args = [state];
      if (everyone > 0) {
        group.send('AgentState', args, options);
        delivered += everyone;
      }
      if (perAgent) {
        const some = this.table.onlyAgent('AgentState', state.id);
        if (some && some.size > 0) {
          clients.clients([...some]).send('AgentState', args, options);
          delivered += some.size;
        }
      }
    }
    this.metrics.out('AgentState', delivered);
  }

  /** One AgentStateBatch per publisher batch; a newer batch of the same shape replaces a queued one. */
  private batched(states: readonly AgentState[], sourceKey: string): void {
    const everyone = this.table.everyone('AgentStateBatch').length;
    const key = `AgentStateBatch:${sourceKey}:${states[0].id}:${states.length}`;
    let messages = 0;
    if (everyone > 0) {
      this.groupProxy('AgentStateBatch').send('AgentStateBatch', [{ states }], { coalesceKey: key });
      messages += everyone;
    }
    if (this.table.hasPerAgent('AgentStateBatch')) {
      const perConnection = new Map<string, AgentState[]>();
      for (const state of states) {
        const some = this.table.onlyAgent('AgentStateBatch', state.id);
        if (!some) continue;
        for (const id of some) {
          let list = perConnection.get(id);
          if (!list) perConnection.set(id, (list = []));
          list.push(state);
        }
      }
      const clients = this.hub().clients;
      for (const [connectionId, list] of perConnection) {
        clients.client(connectionId).send('AgentStateBatch', [{ states: list }], { coalesceKey: key });
        messages++;
      }
    }
    this.metrics.out('AgentStateBatch', messages);
  }

  private groupProxy(topic: TopicName): ClientProxy {
    let proxy = this.proxies.get(topic);
    if (!proxy) this.proxies.set(topic, (proxy = this.hub().clients.group(groupOf(topic))));
    return proxy;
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
