import { z } from 'zod';
import {
  AgentAnnouncement,
  AgentCommand,
  AgentRemoved,
  AgentSnapshot,
  AgentState,
  AgentStateBatch,
  OwnershipChanged,
} from './agents';
import { HubTime, Id, OwnerKind } from './primitives';
import { ConvoyPlan, NoFlyZone, SarOperation, WorldDescription } from './world';
import { ConflictAdvisory } from './conflicts';

// The CAM hub at /hub: the methods a client calls, and the client methods the hub calls.

/** Bumped on any incompatible change of a schema below. */
export const PROTOCOL_VERSION = 1;

/** Topics: each arrives at a subscriber as the client method of the same name, with one argument. */
export const TOPICS = {
  AgentAnnouncement,
  AgentState,
  AgentStateBatch,
  AgentCommand,
  AgentRemoved,
  OwnershipChanged,
  NoFlyZone,
  SarOperation,
  ConvoyPlan,
  ConflictAdvisory,
} as const;
export type TopicName = keyof typeof TOPICS;
export const TopicName = z.enum(Object.keys(TOPICS) as [TopicName, ...TopicName[]]);
export type TopicPayload<T extends TopicName> = z.infer<(typeof TOPICS)[T]>;

/** First call of every client: who it is and which protocol it speaks. */
export const Hello = z.object({
  protocolVersion: z.number().int().positive().describe('the protocol version this client speaks; must equal the hub\'s'),
  ownerId: Id.describe('stable identity of this client (a tab keeps it across reloads)'),
  ownerKind: OwnerKind,
  name: z.string().max(80).optional().describe('display name'),
  /** Workers only: how many agents this worker will adopt. */
  capacity: z.number().int().nonnegative().max(100_000).optional().describe('workers only: how many agents this worker will adopt'),
}).meta({ id: 'Hello', description: 'first call of every client: who it is and which protocol it speaks' });
export type Hello = z.infer<typeof Hello>;

export const Welcome = z.object({
  protocolVersion: z.number().int().positive().describe('the hub\'s protocol version'),
  connectionId: z.string().describe('SignalR connection id of this connection'),
  world: WorldDescription,
  hubTime: HubTime,
}).meta({ id: 'Welcome', description: 'what the hub tells a client that said Hello: its protocol version, the connection id, the world and the hub clock' });
export type Welcome = z.infer<typeof Welcome>;

export const Subscription = z.object({
  topics: z.array(TopicName).min(1).describe('topic names to receive (at least one)'),
  /** Restrict agent topics to these agents; omit for every agent. */
  agentIds: z.array(Id).max(10_000).optional().describe('restrict agent topics to these agents; omit for every agent'),
  /** Receive states as AgentStateBatch messages instead of one AgentState per agent. */
  batched: z.boolean().optional().describe('receive states as AgentStateBatch messages instead of one AgentState per agent'),
}).meta({ id: 'Subscription', description: 'which topics (and agents) a connection receives' });
export type Subscription = z.infer<typeof Subscription>;

/** What a client that subscribes gets first: the world as it is now. */
export const WorldSnapshot = z.object({
  world: WorldDescription,
  hubTime: HubTime,
  agents: z
    .array(AgentSnapshot.extend({ epoch: z.number().int().nonnegative().describe('current ownership epoch') }))
    .describe('every live agent with its last state, active command and ownership epoch'),
  zones: z.array(NoFlyZone).describe('no-fly zones known to the hub (inactive ones close nothing)'),
  convoys: z.array(ConvoyPlan).describe('convoys'),
  operations: z.array(SarOperation).describe('SAR operations known to the hub'),
}).meta({ id: 'WorldSnapshot', description: 'the world as it is now: what a client that subscribes gets first' });
export type WorldSnapshot = z.infer<typeof WorldSnapshot>;

/** Hub method ReleaseAgents: an owner hands some of its agents to the hub, which gives them to a worker now. */
export const ReleaseAgents = z.object({
  ids: z.array(Id).min(1).max(5_000).describe("ids of the caller's own agents to hand over"),
}).meta({ id: 'ReleaseAgents', description: 'an owner hands some of its agents over to a worker now (as if it had left)' });
export type ReleaseAgents = z.infer<typeof ReleaseAgents>;

/** Client method AdoptAgents (hub to worker): agents this worker owns from now on, with what it needs to fly them on. */
export const AdoptAgents = z.object({
  agents: z.array(AgentSnapshot).min(1).max(5_000).describe("each agent's announcement (with the new epoch), last state, active command and the hub time of that state"),
  reason: OwnershipChanged.shape.reason.describe('why the agents changed owner (as in OwnershipChanged)'),
  hubTime: HubTime.describe('hub time at which the hand-over was decided'),
}).meta({ id: 'AdoptAgents', description: 'sent by the hub to a worker: agents it owns from now on, to fly on from their last state without a jump' });
export type AdoptAgents = z.infer<typeof AdoptAgents>;

/** Client methods that are not topics: name -> argument schema (the hub calls them on one connection). */
export const CLIENT_METHODS = {
  AdoptAgents,
} as const;
export type ClientMethodName = keyof typeof CLIENT_METHODS;

/** Hub methods (client to server): name -> argument schema. */
export const HUB_METHODS = {
  Hello,
  Subscribe: Subscription,
  Unsubscribe: Subscription,
  Announce: AgentAnnouncement,
  PublishState: AgentState,
  PublishStates: AgentStateBatch,
  SendCommand: AgentCommand,
  RemoveAgent: AgentRemoved,
  ReleaseAgents,
  PublishNoFlyZone: NoFlyZone,
  PublishSarOperation: SarOperation,
  PublishConvoyPlan: ConvoyPlan,
} as const;
export type HubMethodName = keyof typeof HUB_METHODS | 'GetSnapshot' | 'Time';

/** Error sent as the `error` of a refused invocation: `<Topic>: <field path>: <problem>`. */
export const ProtocolError = z.object({ message: z.string() });
