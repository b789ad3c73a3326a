// A Fanout that records what it was asked to deliver, for tests of one module with no hub.
import type { AgentState, ClientMethodArg, ClientMethodName, Subscription, TopicPayload, Region } from '@cam/protocol';
import type { EventOptions, EventTopic, Fanout } from '../../../../src/cam/fanout';

export type Delivery =
  | { kind: 'event'; topic: EventTopic; payload: unknown; options: EventOptions }
  | { kind: 'states'; states: readonly AgentState[]; sourceKey: string }
  | { kind: 'to'; connectionId: string; method: ClientMethodName; payload: unknown };

export class RecordingFanout implements Fanout {
  readonly deliveries: Delivery[] = [];

  subscribe(_connectionId: string, _subscription: Subscription): void {}
  unsubscribe(_connectionId: string, _subscription: Subscription): void {}
  updateRegion(_connectionId: string, _region: Region | null): void {}
  dropConnection(_connectionId: string): void {}

  publishEvent<T extends EventTopic>(topic: T, payload: TopicPayload<T>, options: EventOptions = {}): void {
    this.deliveries.push({ kind: 'event', topic, payload, options });
  }

  publishStates(states: readonly AgentState[], sourceKey: string): void {
    this.deliveries.push({ kind: 'states', states, sourceKey });
  }

  sendTo<M extends ClientMethodName>(connectionId: string, method: M, payload: ClientMethodArg<M>): void {
    this.deliveries.push({ kind: 'to', connectionId, method, payload });
  }

  /** Payloads of one event topic, in order. */
  events<T extends EventTopic>(topic: T): TopicPayload<T>[] {
    return this.deliveries.flatMap((d) => (d.kind === 'event' && d.topic === topic ? [d.payload as TopicPayload<T>] : []));
  }
}
