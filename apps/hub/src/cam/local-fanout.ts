import {
  TOPICS,
  encodeStateFrameFromColumns,
  encodeStateFrameWithHandles,
  type AgentAnnouncement,
  type AgentState,
  type ClientMethodArg,
  type ClientMethodName,
  type Region,
  type Subscription,
  type TopicName,
  type TopicPayload,
} from '@cam/protocol';
import type { ClientProxy, HubContext } from '../signalr/types';
import { systemClock, type Clock } from '../signalr/clock';
import type { CamMetrics } from '../metrics';
import { sendClientMethod } from './client-methods';
import { CamError } from './errors';
import type { EventOptions, EventTopic, Fanout } from './fanout';
import { AgentHandles } from './handles';
import { InterestTable, STATE_TOPICS, regionCells, type StateTopic } from './interest';
import { SpatialIndex } from './spatial-index';
import { RegionDelivery } from './region-delivery';
import { SubscriptionTable, deliveryTopics } from './subscriptions';

// Fan-out to the subscribers of this process through the SignalR hub context. The SignalR layer
// serializes a message once per hub protocol and queues it per receiver; coalesce keys let a newer
// state replace a queued older one. Subscribers of a topic for every agent are also kept in a
// SignalR group per topic, the cheapest target for a send; narrowed ones are addressed by id.
// States never go back to the connection that published them (a group send with an exclusion).

const groupOf = (topic: TopicName) => `cam:${topic}`;

export interface LocalFanoutOptions {
  /** Hub time for the far-rate slots of region subscriptions; the system clock by default. */
  clock?: Clock;
  /**
   * Agent handles of compact frames (shared with the snapshots); a fresh numbering on `clock` by
   * default. Given, they must read the same clock (frames are keyed by the reuse delay's period).
   */
  handles?: AgentHandles;
}

export class LocalFanout implements Fanout {
  readonly table = new SubscriptionTable();
  /** Region subscriptions, by grid cell. */
  readonly interest = new InterestTable();
  /** Every agent's cell, handle and newest state (in the columns frames are gathered from, and as the object). */
  readonly index: SpatialIndex;
  readonly handles: AgentHandles;
  private readonly clock: Clock;
  /** States to region subscribers. */
  readonly regions: RegionDelivery;
  /** connectionId -> topics whose group it is in. */
  private readonly joined = new Map<string, Set<TopicName>>();

  constructor(
    private readonly hub: () => HubContext,
    private readonly metrics: CamMetrics,
    options: LocalFanoutOptions = {},
  ) {
    this.clock = options.clock ?? systemClock;
    this.handles = options.handles ?? new AgentHandles(undefined, { clock: this.clock });
    this.index = new SpatialIndex(this.handles);
    this.regions = new RegionDelivery(hub, metrics, this.interest, this.index, this.handles.space, this.clock);
  }

  subscribe(connectionId: string, subscription: Subscription): void {
    const stateTopics = deliveryTopics(subscription).filter(isStateTopic);
    if (subscription.region) {
      if (subscription.agentIds) throw new CamError('invalid', 'Subscription: region: cannot be combined with agentIds');
      const cells = regionCells(subscription.region, 'Subscription');
      const others = subscription.topics.filter((t) => t !== 'AgentState' && !isStateTopic(t));
      if (others.length > 0) this.table.add(connectionId, { ...subscription, topics: others });
      // A region replaces the connection's whole-world subscription of those topics.
      if (stateTopics.length > 0) {
        this.table.remove(connectionId, { topics: stateTopics });
        this.interest.set(connectionId, stateTopics, subscription.region, cells);
      }
    } else {
      this.table.add(connectionId, subscription);
      if (!subscription.agentIds) this.interest.removeTopics(connectionId, stateTopics);
    }
    this.syncGroups(connectionId);
  }

  unsubscribe(connectionId: string, subscription: Subscription): void {
    this.table.remove(connectionId, subscription);
    if (!subscription.agentIds) this.interest.removeTopics(connectionId, deliveryTopics(subscription));
    this.syncGroups(connectionId);
  }

  /**
   * Moves the region of the connection's state subscription (null: the whole world) and sends it,
   * at once, the latest states of the agents that came into view.
   */
  updateRegion(connectionId: string, region: Region | null): void {
    const interest = this.interest.get(connectionId);
    const whole = [...this.table.topicsOf(connectionId)].filter(([t, f]) => f === 'all' && isStateTopic(t)).map(([t]) => t as StateTopic);
    if (!interest && whole.length === 0) {
      throw new CamError('invalid', 'RegionUpdate: region: this connection has no state subscription for every agent; Subscribe to AgentState first');
    }
    if (region === null) {
      if (!interest) return; // the whole world already
      const topics = [...interest.topics];
      const seen = interest.cells;
      this.interest.drop(connectionId);
      this.table.add(connectionId, { topics });
      this.syncGroups(connectionId);
      const cells: number[] = [];
      for (const cell of this.index.occupied()) if (!seen.has(cell)) cells.push(cell);
      this.regions.sendLatest(connectionId, new Set(topics), cells);
      return;
    }
    const cells = regionCells(region, 'RegionUpdate');
    if (whole.length > 0) {
      this.table.remove(connectionId, { topics: whole });
      this.syncGroups(connectionId);
    }
    const entered = this.interest.set(connectionId, whole, region, cells);
    // A connection that had the whole world has every agent already.
    if (interest) this.regions.sendLatest(connectionId, this.interest.get(connectionId)!.topics, entered);
  }

  dropConnection(connectionId: string): void {
    this.table.drop(connectionId);
    this.interest.drop(connectionId);
    this.regions.drop(connectionId);
    this.index.dropSender(connectionId);
    // The SignalR layer already took a closed connection out of its groups.
    this.joined.delete(connectionId);
  }

  publishEvent<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options: EventOptions = {}): void {
    if (topic === 'AgentAnnouncement') {
      // Every announcement names the agent's handle (for compact frames) and places it in the grid. A
      // handle another agent had goes out in this announcement before any frame names it.
      const a = payload as AgentAnnouncement;
      payload = { ...a, handle: this.handles.announced(a.id) } as TopicPayload<T>;
      this.index.update(a.state, '', this.clock.now(), { far: false, handle: 0 });
    } else if (topic === 'AgentRemoved') {
      // Whatever is kept by the handle goes first; then the handle cools off (handles.ts).
      const id = (payload as TopicPayload<'AgentRemoved'>).id;
      this.index.remove(id);
      this.regions.forget(id);
      this.handles.release(id);
    }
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
    // A state the store took in before its agent's removal but delivered after it (another process's,
    // or a call that raced the removal) is not sent: no state names an agent after its AgentRemoved.
    if (this.handles.cooling > 0) states = this.withoutRemoved(states);
    if (states.length === 0) return;
    // The grid follows every state (UpdateRegion sends the latest ones), regions or not; its columns
    // take each state's fields once, and every frame is gathered from them.
    const n = states.length;
    const far = new Uint8Array(n);
    const handles = new Uint32Array(n);
    const repeats = this.index.updateBatch(states, sender, this.clock.now(), handles, far);
    this.single(states, sender);
    this.batched(states, sender);
    this.frames(states, sender, handles, repeats);
    if (this.interest.size > 0) this.regions.deliver(sender, handles, far, n);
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

  /**
   * One AgentStateFrame per publisher batch, encoded once, to every compact subscriber of the whole
   * world but the publisher: gathered from the index's columns, which hold exactly the batch's states
   * unless an agent is in it twice (`repeats`: then encoded from the states themselves).
   */
  private frames(states: readonly AgentState[], sender: string, handles: Uint32Array, repeats: boolean): void {
    const receivers = this.table.everyone('AgentStateFrame').length - (this.table.getsAll('AgentStateFrame', sender) ? 1 : 0);
    if (receivers <= 0) return;
    const space = this.handles.space;
    const now = this.clock.now();
    const frame = repeats ? encodeStateFrameWithHandles(states, handles, space, now) : encodeStateFrameFromColumns(this.index.columns, handles, handles.length, space, now);
    // Keyed by the reuse delay's period too: a handle is given again a full delay after the last frame
    // naming its old agent, so a frame naming it for the new agent never takes that frame's place in
    // a queue (ahead of the AgentRemoved and the new announcement queued after it).
    const key = `AgentStateFrame:${sender}:${states[0].id}:${states.length}:${Math.floor(now / this.handles.reuseDelayMs)}`;
    sendClientMethod(this.groupProxyExcept('AgentStateFrame', sender), 'AgentStateFrame', { frame }, { coalesceKey: key });
    this.metrics.out('AgentStateFrame', receivers);
  }

  /** The states but those of removed agents (the same array when there is none). */
  private withoutRemoved(states: readonly AgentState[]): readonly AgentState[] {
    const handles = this.handles;
    let i = 0;
    while (i < states.length && !handles.removed(states[i].id)) i++;
    if (i === states.length) return states;
    const kept = states.slice(0, i);
    for (i++; i < states.length; i++) if (!handles.removed(states[i].id)) kept.push(states[i]);
    return kept;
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

function isStateTopic(topic: TopicName): topic is StateTopic {
  return STATE_TOPICS.has(topic);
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
