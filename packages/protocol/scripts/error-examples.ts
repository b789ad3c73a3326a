import { HUB_METHODS, TOPICS, validate } from '../src/index';
import type { z } from 'zod';

// Real error texts for the docs, produced by the same `validate` the hub runs on every inbound message.

export interface ErrorExample {
  what: string;
  /** The hub method that was called, and its argument. */
  method: string;
  value: unknown;
  error: string;
}

const okState = { id: 'vtol-1', seq: 1, t: 0.1, position: [0, 0, 50], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
const circle = { kind: 'circle', center: { lat: 37.775, lon: -122.385 }, radius: 400 };

function refused(what: string, topic: string, schema: z.ZodType, value: unknown): ErrorExample {
  const result = validate(topic, schema, value);
  if (result.ok) throw new Error(`error example "${what}" was accepted; fix scripts/error-examples.ts`);
  const method = what.match(/^`(\w+)`/)?.[1];
  if (!method) throw new Error(`error example "${what}" must start with the method name in backticks`);
  return { what, method, value, error: result.error };
}

export const ERROR_EXAMPLES: ErrorExample[] = [
  refused('`PublishState` with a position of `[0, "north", 50]`', 'AgentState', TOPICS.AgentState, { ...okState, position: [0, 'north', 50] }),
  refused('`PublishState` without `mode`', 'AgentState', TOPICS.AgentState, { ...okState, mode: undefined }),
  refused('`Announce` with `type: "blimp"`', 'AgentAnnouncement', TOPICS.AgentAnnouncement, {
    id: 'b-1', type: 'blimp', ownerId: 'tab-1', ownerKind: 'tab', name: 'Blimp', state: okState,
  }),
  refused('`SendCommand` with `kind: "teleport"`', 'AgentCommand', TOPICS.AgentCommand, {
    agentId: 'vtol-1', command: { kind: 'teleport' }, issuedBy: 'tab-1',
  }),
  refused('`SendCommand` with an empty waypoint list', 'AgentCommand', TOPICS.AgentCommand, {
    agentId: 'vtol-1', command: { kind: 'waypoints', waypoints: [] }, issuedBy: 'tab-1',
  }),
  refused('`PublishNoFlyZone` with a negative radius', 'NoFlyZone', TOPICS.NoFlyZone, {
    id: 'z-1', area: { ...circle, radius: -5 }, active: true,
  }),
  refused('`PublishNoFlyZone` with the ceiling below the floor', 'NoFlyZone', TOPICS.NoFlyZone, {
    id: 'z-1', area: circle, floor: 200, ceiling: 100, active: true,
  }),
  refused('`Subscribe` to an unknown topic', 'Subscription', HUB_METHODS.Subscribe.argument.schema, { topics: ['Weather'] }),
  refused('`Hello` without `ownerKind`', 'Hello', HUB_METHODS.Hello.argument.schema, { protocolVersion: 1, ownerId: 'py-1' }),
  refused('`RemoveAgent` with an id containing a space', 'AgentRemoved', TOPICS.AgentRemoved, { id: 'vtol 1', reason: 'removed' }),
];
