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
import { AgentStateFrame } from './compact';
import { Region, RegionUpdate } from './interest';
import { Vertiport, VertiportSlot, VertiportSlotRequest } from './vertiports';

// The CAM hub at /hub: the methods a client calls, and the client methods the hub calls. Both maps
// below carry every name with its schemas; the hub registers its handlers from HUB_METHODS and the
// client types its calls from it, so a misspelt name or a wrong argument does not compile.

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
  AgentStateFrame,
  Vertiport,
  VertiportSlotRequest,
  VertiportSlot,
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
  ownerToken: z.string().min(1).max(200).optional().describe('the ownerToken the hub gave this ownerId in an earlier Welcome; required when the hub already knows the ownerId'),
}).meta({ id: 'Hello', description: 'first call of every client: who it is and which protocol it speaks' });
export type Hello = z.infer<typeof Hello>;

export const Welcome = z.object({
  protocolVersion: z.number().int().positive().describe('the hub\'s protocol version'),
  connectionId: z.string().describe('SignalR connection id of this connection'),
  world: WorldDescription,
  hubTime: HubTime,
  ownerToken: z.string().describe('secret proving this ownerId: keep it with the id and present it as Hello.ownerToken on every later Hello (reconnects, reloads)'),
}).meta({ id: 'Welcome', description: 'what the hub tells a client that said Hello: its protocol version, the connection id, the world and the hub clock' });
export type Welcome = z.infer<typeof Welcome>;

export const Subscription = z.object({
  topics: z.array(TopicName).min(1).describe('topic names to receive (at least one)'),
  /** Restrict agent topics to these agents; omit for every agent. */
  agentIds: z.array(Id).max(10_000).optional().describe('restrict agent topics to these agents; omit for every agent'),
  /** Receive states as AgentStateBatch messages instead of one AgentState per agent. */
  batched: z.boolean().optional().describe('receive states as AgentStateBatch messages instead of one AgentState per agent'),
  /** 'compact': states arrive as AgentStateFrame (binary columns, agents by handle) instead of AgentState / AgentStateBatch. */
  encoding: z.enum(['json', 'compact']).optional().describe("'compact': states arrive as AgentStateFrame messages (binary columns, agents named by handle) instead of AgentState / AgentStateBatch; default 'json'"),
  /** Only states of agents in this region (level of detail inside); announcements and removals still come for every agent. */
  region: Region.optional().describe('only states of agents in this region, at the rates its level of detail says; other topics are not narrowed. Not with agentIds'),
}).meta({ id: 'Subscription', description: 'which topics (and agents) a connection receives' });
export type Subscription = z.infer<typeof Subscription>;

/** What a client that subscribes gets first: the world as it is now. */
export const WorldSnapshot = z.object({
  world: WorldDescription,
  hubTime: HubTime,
  agents: z
    .array(
      AgentSnapshot.extend({
        epoch: z.number().int().nonnegative().describe('current ownership epoch'),
        handle: z.number().int().positive().optional().describe('the numeric handle naming this agent in compact state frames until its removal (then, after a delay, possibly another agent, from that agent\'s announcement)'),
      }),
    )
    .describe('every live agent with its last state, active command and ownership epoch'),
  handleSpace: z.number().int().nonnegative().optional().describe('names the numbering of agent handles (AgentAnnouncement.handle): a compact frame of another handleSpace is from another hub process and is ignored'),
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

/** What a service lease is held on: exactly one service instance handles a SAR operation or a convoy at a time. */
export const LeaseKind = z.enum(['sar', 'convoy']).describe('sar = a SAR operation (id: the operation id); convoy = a convoy (id: the convoy id)');
export type LeaseKind = z.infer<typeof LeaseKind>;

/** Hub method AcquireLease: take a free or expired lease, or renew one the caller's ownerId holds. */
export const LeaseRequest = z.object({
  kind: LeaseKind,
  id: Id.describe('the operation or convoy id'),
  ttlMs: z.number().int().min(1_000).max(60_000).optional().describe('how long the lease lasts unless renewed, ms (default 5000); renew at a third of it'),
}).meta({ id: 'LeaseRequest', description: 'take or renew the lease on a SAR operation or a convoy; a lease whose holder stops renewing it expires and can be taken over' });
export type LeaseRequest = z.infer<typeof LeaseRequest>;

/** Hub method AcquireLease answers with who holds the lease now. */
export const LeaseResult = z.object({
  held: z.boolean().describe("true when the caller's ownerId holds the lease now"),
  holder: Id.describe('the ownerId holding the lease'),
  ttlMs: z.number().int().nonnegative().describe('ms until the lease expires unless its holder renews it'),
}).meta({ id: 'LeaseResult', description: 'the state of a service lease after AcquireLease' });
export type LeaseResult = z.infer<typeof LeaseResult>;

/** Hub method ReleaseLease: give a lease up (only its holder can). */
export const LeaseRelease = z.object({
  kind: LeaseKind,
  id: Id.describe('the operation or convoy id'),
}).meta({ id: 'LeaseRelease', description: "give up a lease the caller's ownerId holds (an operation ended, a service stops)" });
export type LeaseRelease = z.infer<typeof LeaseRelease>;

/** Client method AdoptAgents (hub to worker): agents this worker owns from now on, with what it needs to fly them on. */
export const AdoptAgents = z.object({
  agents: z.array(AgentSnapshot).min(1).max(5_000).describe("each agent's announcement (with the new epoch), last state, active command and the hub time of that state"),
  reason: OwnershipChanged.shape.reason.describe('why the agents changed owner (as in OwnershipChanged)'),
  hubTime: HubTime.describe('hub time at which the hand-over was decided'),
}).meta({ id: 'AdoptAgents', description: 'sent by the hub to a worker: agents it owns from now on, to fly on from their last state without a jump' });
export type AdoptAgents = z.infer<typeof AdoptAgents>;

/** Hub method Announce answers with the ownership epoch the hub assigned. */
export const AnnounceResult = z.object({
  epoch: z.number().int().nonnegative().describe('ownership epoch the hub assigned; send it in your states'),
});
export type AnnounceResult = z.infer<typeof AnnounceResult>;

/** Why the hub refused a message: the label of the `cam_rejected_messages_total` metric. */
export const RefusalReason = z
  .enum(['invalid', 'no-hello', 'protocol-version', 'not-owner', 'stale-epoch', 'unknown-agent', 'conflict', 'quota', 'forbidden', 'owner-token', 'unavailable'])
  .describe('invalid = failed the schema; no-hello = sent before Hello; protocol-version = another protocol version; not-owner = not the caller\'s agent; stale-epoch = an older ownership epoch; unknown-agent = no such agent; conflict = clashes with the connection\'s Hello; quota = past a limit of the hub (the message names it); forbidden = the caller\'s roles do not allow it; owner-token = Hello claimed a known ownerId without its ownerToken; unavailable = the hub\'s registry (Redis) is unreachable: nothing was stored, try again once /healthz is 200');
export type RefusalReason = z.infer<typeof RefusalReason>;

/** Client method StatesRefused (hub to a state publisher): some states it sent were refused. */
export const StatesRefused = z.object({
  method: z.enum(['PublishState', 'PublishStates']).describe('the hub method that carried the states'),
  reason: RefusalReason.describe('why the (first) refused state was refused'),
  message: z.string().describe('the refusal as an invocation would have failed with it: `<Topic>: <field path>: <problem>`'),
  agentIds: z.array(Id).max(5_000).optional().describe('agents whose states were refused, when the hub could tell (ownership and epoch refusals)'),
}).meta({ id: 'StatesRefused', description: 'sent by the hub to a publisher whose states it refused, so a non-blocking send still learns of it' });
export type StatesRefused = z.infer<typeof StatesRefused>;

/** A schema with the name that documents it and that begins every refusal of it (`<name>: <field>: <problem>`). */
export interface Named<N extends string = string, S extends z.ZodType = z.ZodType> {
  readonly name: N;
  readonly schema: S;
}
const named = <N extends string, S extends z.ZodType>(name: N, schema: S): Named<N, S> => ({ name, schema });

/** One hub method: its single argument (or none) and its result (or none: a void completion). */
export interface HubMethodSpec {
  readonly argument: Named | null;
  readonly result: Named | null;
  /**
   * True for the methods meant to be sent without waiting (a SignalR send: no invocation id, no
   * completion). Their refusals also reach the sender as the client method StatesRefused.
   */
  readonly nonBlocking?: true;
}

/** Hub methods (client to hub): name -> argument and result. Both ends are typed from this map. */
export const HUB_METHODS = {
  Hello: { argument: named('Hello', Hello), result: named('Welcome', Welcome) },
  Subscribe: { argument: named('Subscription', Subscription), result: named('WorldSnapshot', WorldSnapshot) },
  Unsubscribe: { argument: named('Subscription', Subscription), result: null },
  Announce: { argument: named('AgentAnnouncement', AgentAnnouncement), result: named('AnnounceResult', AnnounceResult) },
  PublishState: { argument: named('AgentState', AgentState), result: null, nonBlocking: true },
  PublishStates: { argument: named('AgentStateBatch', AgentStateBatch), result: null, nonBlocking: true },
  SendCommand: { argument: named('AgentCommand', AgentCommand), result: null },
  RemoveAgent: { argument: named('AgentRemoved', AgentRemoved), result: null },
  ReleaseAgents: { argument: named('ReleaseAgents', ReleaseAgents), result: null },
  PublishNoFlyZone: { argument: named('NoFlyZone', NoFlyZone), result: null },
  PublishSarOperation: { argument: named('SarOperation', SarOperation), result: null },
  PublishConvoyPlan: { argument: named('ConvoyPlan', ConvoyPlan), result: null },
  PublishConflictAdvisory: { argument: named('ConflictAdvisory', ConflictAdvisory), result: null },
  PublishVertiport: { argument: named('Vertiport', Vertiport), result: null },
  RequestVertiportSlot: { argument: named('VertiportSlotRequest', VertiportSlotRequest), result: null },
  PublishVertiportSlot: { argument: named('VertiportSlot', VertiportSlot), result: null },
  GetSnapshot: { argument: null, result: named('WorldSnapshot', WorldSnapshot) },
  Time: { argument: null, result: named('HubTime', HubTime) },
  UpdateRegion: { argument: named('RegionUpdate', RegionUpdate), result: null },
  AcquireLease: { argument: named('LeaseRequest', LeaseRequest), result: named('LeaseResult', LeaseResult) },
  ReleaseLease: { argument: named('LeaseRelease', LeaseRelease), result: null },
} as const satisfies Record<string, HubMethodSpec>;

export type HubMethods = typeof HUB_METHODS;
export type HubMethodName = keyof HubMethods;
/** Every hub method name, in the order of the map. */
export const HUB_METHOD_NAMES = Object.keys(HUB_METHODS) as HubMethodName[];

type ArgumentSchema<M extends HubMethodName> = HubMethods[M]['argument'] extends Named<string, infer S> ? S : never;
type ResultSchema<M extends HubMethodName> = HubMethods[M]['result'] extends Named<string, infer S> ? S : never;

/** The argument as the hub's handler gets it: parsed, defaults filled in; undefined for a method without one. */
export type HubMethodArg<M extends HubMethodName> = HubMethods[M]['argument'] extends null ? undefined : z.output<ArgumentSchema<M>>;
/** What a caller passes: `[]` for a method without argument, else `[value]` as a sender may write it (defaults optional). */
export type HubMethodArgs<M extends HubMethodName> = HubMethods[M]['argument'] extends null ? [] : [argument: z.input<ArgumentSchema<M>>];
/** What the method answers with; void for a bare completion. */
export type HubMethodResult<M extends HubMethodName> = HubMethods[M]['result'] extends null ? void : z.output<ResultSchema<M>>;
/** The methods a client sends without waiting (PublishState, PublishStates). */
export type HubSendMethodName = { [M in HubMethodName]: HubMethods[M] extends { nonBlocking: true } ? M : never }[HubMethodName];
export const HUB_SEND_METHODS = HUB_METHOD_NAMES.filter((m) => 'nonBlocking' in HUB_METHODS[m]) as HubSendMethodName[];

/**
 * Client methods (hub to client): name -> the schema of their one argument. Every topic is one (a
 * subscriber gets it as the client method of the same name); AdoptAgents and StatesRefused go to one
 * connection.
 */
export const CLIENT_METHODS = {
  ...TOPICS,
  AdoptAgents,
  StatesRefused,
} as const;
export type ClientMethods = typeof CLIENT_METHODS;
export type ClientMethodName = keyof ClientMethods;
export const CLIENT_METHOD_NAMES = Object.keys(CLIENT_METHODS) as ClientMethodName[];
/** The one argument of a client method, as the hub sends it (parsed: defaults filled in). */
export type ClientMethodArg<M extends ClientMethodName> = z.output<ClientMethods[M]>;

/** Error sent as the `error` of a refused invocation: `<Topic>: <field path>: <problem>`. */
export const ProtocolError = z.object({ message: z.string() });
