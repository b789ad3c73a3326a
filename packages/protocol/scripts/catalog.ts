import type { z } from 'zod';
import { AnnounceResult, CLIENT_METHODS, HUB_METHODS, HUB_METHOD_NAMES, HubTime, LeaseResult, TOPICS, Welcome, WorldSnapshot } from '../src/index';
import type { HubMethodName, TopicName } from '../src/index';

// What the generator exports and documents: every topic, every hub method with its argument and result,
// and, for the docs, who publishes and who receives each topic.

/**
 * io 'input' describes what a sender may send: fields with a default (NoFlyZone floor/ceiling) are optional
 * and unknown fields are ignored. io 'output' describes what the hub sends back after parsing: defaults are
 * filled in, so those fields are always present, and nothing else is.
 */
export type SchemaIo = 'input' | 'output';

export interface SchemaEntry {
  name: string;
  schema: z.ZodType;
  io: SchemaIo;
  /** Why this schema exists, one line, for index.json and the docs. */
  role: string;
}

export interface TopicInfo {
  name: TopicName;
  publishedBy: string;
  receivedBy: string;
  /** Extra delivery rules worth knowing. */
  notes: string[];
}

export interface MethodInfo {
  name: HubMethodName;
  /** Schema name of the single argument, or null for methods without one. */
  argument: string | null;
  /** Schema name of the result, or null when the method answers with no value (a void completion). */
  result: string | null;
  summary: string;
}

export const TOPIC_INFO: TopicInfo[] = [
  {
    name: 'AgentAnnouncement',
    publishedBy: 'the owner of a new agent (tab, worker, service, external program), by calling `Announce`',
    receivedBy: 'subscribers of the topic',
    notes: [
      'The hub fills in `epoch` (the ownership epoch) before forwarding; the caller gets it as the result of `Announce`.',
      '`ownerId` and `ownerKind` must be the ones the caller gave in `Hello`, and `state.id` must equal `id`.',
      'Announcing an id again from the same `ownerId` (a reloaded tab) reclaims the agent: its epoch grows and `OwnershipChanged` (reason `reclaimed`) follows. An id owned by someone else is refused.',
    ],
  },
  {
    name: 'AgentState',
    publishedBy: 'the current owner of the agent, by calling `PublishState` or `PublishStates`',
    receivedBy: 'subscribers of the topic (restricted to `agentIds` when the subscription names some)',
    notes: [
      'State is state-like: when a receiver falls behind, a newer state of the same agent replaces the one still queued for it, so a slow receiver gets the newest state and never a backlog, and others are not delayed.',
      'A subscription with `batched: true` receives states as `AgentStateBatch` messages instead.',
      'The publisher does not get its own states back, even when it subscribed to the topic: the hub sends them to every subscriber but their sender.',
    ],
  },
  {
    name: 'AgentStateBatch',
    publishedBy: 'an owner publishing many agents at once, by calling `PublishStates` (every state must be its own)',
    receivedBy: 'subscribers of `AgentState` whose subscription says `batched: true`, and subscribers of the topic `AgentStateBatch` itself',
    notes: [
      'Each state in a batch obeys the same ownership and epoch rules as a single `AgentState`. A batch that fails validation is refused as a whole; when only some states break an ownership rule, the others are applied and delivered, and the error names the first refused one (`AgentStateBatch: states.3.id: ...`) and how many were refused. The sender gets the error as the client method `StatesRefused` (and, when it invoked `PublishStates` rather than sent it, as the completion\'s error too).',
      'Receivers get one batch per publisher batch (restricted to their `agentIds`); a newer batch of the same publisher and shape replaces one still queued for a slow receiver.',
    ],
  },
  {
    name: 'AgentCommand',
    publishedBy: 'anyone (a tab, an operator, the convoy or SAR service), by calling `SendCommand`',
    receivedBy: 'the current owner of the agent, whether or not it subscribed; subscribers of the topic (monitors) get a copy',
    notes: [
      'Commands are delivered reliably and in order per sender; they are never coalesced.',
      'The hub keeps the last command of each agent; it is part of the agent\'s entry in `WorldSnapshot` and goes with the agent when a worker adopts it.',
      'A command for an agent that does not exist is refused: `AgentCommand: agentId: no agent \'vtol-9\'`.',
    ],
  },
  {
    name: 'AgentRemoved',
    publishedBy: 'the owner of the agent, by calling `RemoveAgent`; the hub itself (reason `owner-left`) when an owner went away, on a hub without worker hand-over',
    receivedBy: 'subscribers of the topic',
    notes: [
      'The hub sets `by` to the remover\'s `ownerId`. Only the owner may remove an agent, except an operator: a client of `ownerKind` `external` or `service` may remove any agent with reason `operator`.',
      'With worker hand-over, this is the only way an agent leaves the world: agents of an owner that went away are adopted, not removed.',
    ],
  },
  {
    name: 'OwnershipChanged',
    publishedBy: 'the hub, when an agent changes owner (a worker adopts it, its tab reclaims it)',
    receivedBy: 'subscribers of the topic',
    notes: [
      '`epoch` only grows. After this message, states from the previous owner are refused.',
      'A worker that adopts agents gets them as the client method `AdoptAgents` (see [AdoptAgents](#adoptagents)); the `OwnershipChanged` of each goes to subscribers as usual.',
    ],
  },
  {
    name: 'NoFlyZone',
    publishedBy: 'the SAR service, operators, any client, by calling `PublishNoFlyZone` (same `id` again replaces it; `active: false` lifts it)',
    receivedBy: 'subscribers of the topic (the convoy service reroutes around active zones)',
    notes: [
      'Senders may omit `floor` (default 0) and `ceiling` (default 1000); receivers always get both, as the hub parsed them.',
      'The weather service (`cam weather`) closes the area a moving hazard cell sweeps around its predicted encounter with a convoy (id `hazard-<cell>`), and puts the cell itself in `cell`: where it is at hub time `at`, its drift and radius, and its end `until`, so viewers draw it moving (centre + velocity x (now - at)).',
    ],
  },
  {
    name: 'SarOperation',
    publishedBy: 'the SAR service, by calling `PublishSarOperation` (same `id` again updates it)',
    receivedBy: 'subscribers of the topic',
    notes: [],
  },
  {
    name: 'ConvoyPlan',
    publishedBy: 'the convoy service, by calling `PublishConvoyPlan` (same `id` again replaces the plan; `revision` grows with each replan)',
    receivedBy: 'subscribers of the topic; member agents are also sent an `AgentCommand` of kind `convoy`',
    notes: [],
  },
  {
    name: 'ConflictAdvisory',
    publishedBy: 'the conflict service, by calling `PublishConflictAdvisory`, once per detection cycle while any pair is in conflict (and once more when the last one clears)',
    receivedBy: 'subscribers of the topic (the browser draws a line per pair, coloured by time to conflict)',
    notes: [
      'Detection is state-based: straight-line projection over `lookahead`, a conflict when the horizontal closest approach is inside `rpz` while the vertical gap is inside +-`hpz`, entered before `lookahead` and not yet left. Times are seconds after `t`.',
      'Resolutions are also sent to the agents as ordinary `AgentCommand`s of kind `velocity` (and later `waypoints`, to resume the route), issued by the conflict service: subscribers of `AgentCommand` see them.',
      'Advisories are transient: the hub relays each to the subscribers connected at the time and keeps none, so a `WorldSnapshot` holds no advisory; a client that subscribes late waits for the next cycle (one per `period`, 1 s by default). An empty `conflicts` list means every earlier conflict has cleared.',
      'An unbounded `tin` or `tout` (no relative motion inside the zone) is sent as null; the hub reads null as absent, so subscribers get the field left out.',
    ],
  },
  {
    name: 'AgentStateFrame',
    publishedBy: 'the hub, from the states owners publish (`PublishState`, `PublishStates`)',
    receivedBy: "subscribers of `AgentState` whose subscription says `encoding: 'compact'`, and subscribers of the topic `AgentStateFrame` itself",
    notes: [
      'The states of one publisher batch in the binary layout of [Compact state frames](#compact-state-frames): columns of typed arrays, agents named by the `handle` of their announcement and snapshot entry. MessagePack connections get the frame as bin, JSON connections as base64 text.',
      'Coalesced like `AgentStateBatch`: a newer frame of the same publisher and batch shape replaces one still queued for a slow receiver. With a `region`, a frame holds only the grid cells of the region (see [Interest management](#interest-management)).',
    ],
  },
  {
    name: 'Vertiport',
    publishedBy: 'the vertiport service (`cam vertiports`), by calling `PublishVertiport`: on every change of a pad or the queue, and again every few seconds; operators may announce new ones (the browser panel does), which the service then schedules',
    receivedBy: 'subscribers of the topic (the browser draws the pads, coloured by status, and the queue)',
    notes: [
      'Pads and fixes are offsets in metres (east, north, up) from `position`, so a vertiport is the same place in any world: a receiver adds them to the ENU position of `position` around its world origin.',
      'Holding pattern: an arrival that reaches the approach fix before its slot flies circles of `holding.radius` around the fix, at `holdLevel x holding.spacing` above it, until its slot start minus its final approach time.',
      'Transient: the hub keeps no vertiport; a late subscriber gets each one with its next publication (every few seconds).',
    ],
  },
  {
    name: 'VertiportSlotRequest',
    publishedBy: 'the owner or operator of a vehicle, by calling `RequestVertiportSlot` (the same `requestId` again updates the eta, e.g. a late arrival, or with `cancel` withdraws it)',
    receivedBy: 'subscribers of the topic (the vertiport service)',
    notes: ['Members of a convoy ask with the same `group` (id and size): the service assigns them consecutive slots once all have asked.'],
  },
  {
    name: 'VertiportSlot',
    publishedBy: 'the vertiport service, by calling `PublishVertiportSlot`: once per request, again on every revision (`revision` grows) until it is `frozen`, and when it is completed or cancelled',
    receivedBy: 'subscribers of the topic (the vehicle\'s owner flies to the approach fix, holds if early and takes its pad at `start`)',
    notes: ['Policies (`Vertiport.policy`): `fcfs` assigns each request once, in the order the requests came, at max(eta, the pad\'s last release); `rolling-horizon` re-sequences the unfrozen requests on each change to minimise their total delay, freezing a slot once it is within the horizon of its start.'],
  },
];

/** One line per hub method for the docs; a method of HUB_METHODS without one does not compile. */
const METHOD_SUMMARY: Record<HubMethodName, string> = {
  Hello: 'Identify yourself and check the protocol version. Must be the first call. Keep `Welcome.ownerToken` with your `ownerId` and send it as `ownerToken` in every later Hello with that id: the hub refuses a known ownerId without it. `ownerKind` service, worker and bridge need that role (docs/security.md).',
  Subscribe:
    'Start receiving the named topics (added to what the connection already gets); answers with the world as it is now, its agents narrowed to `agentIds` when given.',
  Unsubscribe: 'Stop receiving the named topics; with `agentIds`, only those agents of a subscription that named agents.',
  Announce: 'Add an agent to the world, owned by the caller.',
  PublishState: "Publish one of your agents' state. Send it without waiting (no completion); refusals come back as `StatesRefused`.",
  PublishStates:
    "Publish many of your agents' states in one message (preferred). Send it without waiting (no completion); refusals come back as `StatesRefused`.",
  SendCommand: "Send a command to an agent; the hub delivers it to the agent's owner.",
  RemoveAgent: 'Remove one of your agents from the world.',
  ReleaseAgents: 'Hand some of your own agents to a headless worker now, as if you had left (hubs with worker hand-over only).',
  PublishNoFlyZone: 'Create, replace or lift a no-fly zone.',
  PublishSarOperation: 'Create or update a search-and-rescue operation.',
  PublishConvoyPlan: 'Create or replace a convoy plan.',
  PublishConflictAdvisory: 'Relay a conflict advisory to the subscribers of `ConflictAdvisory`. Not stored: snapshots hold no advisories.',
  PublishVertiport: 'Announce, update or (with `active: false`) remove a vertiport; relayed to the subscribers of `Vertiport`. Not stored: the vertiport service publishes each vertiport again every few seconds.',
  RequestVertiportSlot: 'Ask the vertiport service for a pad and a time for one of your vehicles (or withdraw the request with `cancel`); relayed to the subscribers of `VertiportSlotRequest`. The answer comes as a `VertiportSlot`.',
  PublishVertiportSlot: 'The vertiport service answers a slot request (and revises the slot until it is frozen); relayed to the subscribers of `VertiportSlot`.',
  GetSnapshot: 'The world as it is now, without subscribing.',
  Time: "The hub's clock, for estimating your offset to it.",
  UpdateRegion:
    'Move the region of your state subscription (null: the whole world). Agents that come into it are sent with their latest state before this call completes; others stop when they leave it.',
  AcquireLease: 'Take or renew the lease of a SAR operation or a convoy (services): only the holder handles it. Renew at a third of `ttlMs`; a lease not renewed expires and the next instance that asks takes it over.',
  ReleaseLease: 'Give up a lease you hold (the operation ended, the service stops).',
};

/** Every hub method in the order of HUB_METHODS, its argument and result named as in the map. */
export const METHOD_INFO: MethodInfo[] = HUB_METHOD_NAMES.map((name) => {
  const { argument, result } = HUB_METHODS[name];
  return { name, argument: argument?.name ?? null, result: result?.name ?? null, summary: METHOD_SUMMARY[name] };
});

/** Every schema file the generator writes: topics, then method arguments, then results. */
export function schemaEntries(): SchemaEntry[] {
  const entries: SchemaEntry[] = [];
  // Every topic of the protocol, in its order; a topic missing from TOPIC_INFO fails the docs with a clear error.
  for (const name of Object.keys(TOPICS) as TopicName[]) {
    entries.push({ name, schema: TOPICS[name], io: 'input', role: `topic ${name}` });
  }
  entries.push({ name: 'Hello', schema: HUB_METHODS.Hello.argument.schema, io: 'input', role: 'argument of Hello' });
  entries.push({ name: 'Subscription', schema: HUB_METHODS.Subscribe.argument.schema, io: 'input', role: 'argument of Subscribe and Unsubscribe' });
  entries.push({ name: 'ReleaseAgents', schema: HUB_METHODS.ReleaseAgents.argument.schema, io: 'input', role: 'argument of ReleaseAgents' });
  entries.push({ name: 'RegionUpdate', schema: HUB_METHODS.UpdateRegion.argument.schema, io: 'input', role: 'argument of UpdateRegion' });
  entries.push({ name: 'AdoptAgents', schema: CLIENT_METHODS.AdoptAgents, io: 'output', role: 'client method AdoptAgents, sent by the hub to a worker' });
  entries.push({ name: 'StatesRefused', schema: CLIENT_METHODS.StatesRefused, io: 'output', role: 'client method StatesRefused, sent by the hub to a publisher whose states it refused' });
  entries.push({ name: 'Welcome', schema: Welcome, io: 'output', role: 'result of Hello' });
  entries.push({ name: 'WorldSnapshot', schema: WorldSnapshot, io: 'output', role: 'result of Subscribe and GetSnapshot' });
  entries.push({ name: 'AnnounceResult', schema: AnnounceResult, io: 'output', role: 'result of Announce' });
  entries.push({ name: 'HubTime', schema: HubTime, io: 'output', role: 'result of Time' });
  entries.push({ name: 'LeaseRequest', schema: HUB_METHODS.AcquireLease.argument.schema, io: 'input', role: 'argument of AcquireLease' });
  entries.push({ name: 'LeaseRelease', schema: HUB_METHODS.ReleaseLease.argument.schema, io: 'input', role: 'argument of ReleaseLease' });
  entries.push({ name: 'LeaseResult', schema: LeaseResult, io: 'output', role: 'result of AcquireLease' });
  return entries;
}
