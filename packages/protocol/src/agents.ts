import { z } from 'zod';
import { Attitude, FlightMode, HubTime, Id, OwnerKind, Position, Velocity, VehicleType } from './primitives';

// Topics about agents: announcement, state, command, removal, ownership.

/** One agent's kinematic state at one simulation instant, as its owner publishes it. */
export const AgentState = z.object({
  id: Id.describe('agent id'),
  seq: z.number().int().nonnegative().describe('per-agent sequence number, grows by one per published state'),
  t: z.number().nonnegative().describe('owner simulation time, seconds (tick * dt)'),
  position: Position.describe('metres, local ENU'),
  velocity: Velocity.describe('metres per second, local ENU'),
  attitude: Attitude,
  mode: FlightMode,
  epoch: z.number().int().nonnegative().optional().describe('ownership epoch the owner believes it holds; a stale epoch is refused'),
}).meta({ id: 'AgentState', description: "one agent's kinematic state at one simulation instant, as its owner publishes it" });
export type AgentState = z.infer<typeof AgentState>;

/** Several states in one message (the bulk of the traffic). */
export const AgentStateBatch = z.object({
  states: z.array(AgentState).min(1).max(5_000).describe("states of any of the publisher's agents, in any order"),
}).describe('several states in one message (the bulk of the traffic)');
export type AgentStateBatch = z.infer<typeof AgentStateBatch>;

export const AgentAnnouncement = z.object({
  id: Id.describe('agent id, unique in the world'),
  type: VehicleType,
  ownerId: Id.describe('stable owner identity (a tab keeps it across reloads)'),
  ownerKind: OwnerKind,
  name: z.string().min(1).max(80).describe('display name'),
  state: AgentState.describe('initial state'),
  epoch: z.number().int().nonnegative().optional().describe('ownership epoch, set by the hub'),
  handle: z.number().int().positive().optional().describe('numeric handle naming the agent in compact state frames, set by the hub: the agent\'s until its removal, then possibly another agent\'s (in that agent\'s announcement, after a reuse delay)'),
}).meta({ id: 'AgentAnnouncement', description: 'a new agent enters the world, owned by its announcer' });
export type AgentAnnouncement = z.infer<typeof AgentAnnouncement>;

/** What a vehicle is told to do. Each kind maps onto one controller of packages/sim. */
export const Command = z.discriminatedUnion('kind', [
  z.object({
    kind: z.literal('hold'),
    position: Position.optional().describe('metres, local ENU; default: where the agent is now'),
  }).describe('hover at a point'),
  z.object({
    kind: z.literal('takeoff'),
    altitude: z.number().positive().max(3_000).describe('metres above the origin (ENU up)'),
  }).describe('climb vertically to an altitude and hold there'),
  z.object({ kind: z.literal('land') }).describe('descend and land where the agent is'),
  z.object({
    kind: z.literal('waypoints'),
    waypoints: z.array(Position).min(1).max(1_000).describe('metres, local ENU, flown in order'),
    tolerance: z.number().positive().max(1_000).optional().describe('arrival radius, metres; default per vehicle'),
    speed: z.number().positive().max(150).optional().describe('cruise speed, metres per second; default per vehicle'),
    loop: z.boolean().optional().describe('start again at the first waypoint after the last'),
  }).describe('fly through waypoints in order'),
  z.object({
    kind: z.literal('velocity'),
    velocity: Velocity.describe('metres per second, local ENU'),
  }).describe('hold a velocity'),
  z.object({
    kind: z.literal('attitude'),
    attitude: Attitude.describe('commanded [roll, pitch, yaw], radians'),
    climbRate: z.number().min(-30).max(30).optional().describe('metres per second, up positive; default 0'),
  }).describe('hold an attitude (direct control)'),
  z.object({
    kind: z.literal('convoy'),
    convoyId: Id.describe('fly as a member of this convoy (see ConvoyPlan)'),
  }).describe('join a convoy and follow the N-convoy model'),
]).meta({ id: 'Command', description: 'what a vehicle is told to do, chosen by kind' });
export type Command = z.infer<typeof Command>;
export type CommandKind = Command['kind'];

export const AgentCommand = z.object({
  agentId: Id.describe('the agent commanded'),
  command: Command,
  issuedBy: Id.describe('owner id of the issuer (a tab, service, operator)'),
  commandId: Id.optional().describe('optional id for tracing'),
}).describe("a command for one agent, delivered to the agent's owner");
export type AgentCommand = z.infer<typeof AgentCommand>;

export const RemovalReason = z.enum(['removed', 'operator', 'owner-left', 'expired']).meta({
  id: 'RemovalReason',
  description: 'removed = by its owner; operator = by an operator; owner-left = its owner went away and nobody adopted it; expired = held by the hub (owner gone, no worker had room) for longer than CAM_HELD_TTL',
});
export type RemovalReason = z.infer<typeof RemovalReason>;

export const AgentRemoved = z.object({
  id: Id.describe('agent id'),
  reason: RemovalReason,
  by: Id.optional().describe('who removed it'),
}).describe('an agent left the world');
export type AgentRemoved = z.infer<typeof AgentRemoved>;

/** What a new owner needs to go on flying an agent without a jump. */
export const AgentSnapshot = z.object({
  announcement: AgentAnnouncement,
  state: AgentState.describe('last state received by the hub'),
  command: Command.optional().describe('the active command, if any'),
  receivedAt: HubTime.optional().describe('hub time at which the hub received `state`; an adopter extrapolates from it'),
}).meta({ id: 'AgentSnapshot', description: 'what a new owner needs to go on flying an agent without a jump' });
export type AgentSnapshot = z.infer<typeof AgentSnapshot>;

export const OwnershipChanged = z.object({
  id: Id.describe('agent id'),
  ownerId: Id.describe('the new owner'),
  ownerKind: OwnerKind,
  epoch: z.number().int().positive().describe('grows by at least one on every change'),
  previousOwnerId: Id.optional().describe('the owner before this change'),
  reason: z
    .enum(['owner-left', 'reclaimed', 'worker-left', 'assigned'])
    .describe('owner-left = adopted after its owner went away; reclaimed = its original owner came back; worker-left = moved off a worker that went away; assigned = given by the hub'),
}).describe('an agent has a new owner, under a higher ownership epoch');
export type OwnershipChanged = z.infer<typeof OwnershipChanged>;
