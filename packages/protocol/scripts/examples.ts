import type {
  AdoptAgents,
  AgentAnnouncement,
  AgentCommand,
  AgentRemoved,
  AgentState,
  AgentStateBatch,
  ConflictAdvisory,
  ConvoyPlan,
  Vertiport,
  VertiportSlot,
  VertiportSlotRequest,
  Hello,
  NoFlyZone,
  OwnershipChanged,
  ReleaseAgents,
  SarOperation,
  Subscription,
  Welcome,
  WorldSnapshot,
} from '../src/index';
import { DEFAULT_WORLD, encodeStateFrame } from '../src/index';

// Example messages for the docs and the JSON Schema files. One small, consistent scene over the
// San Francisco waterfront: a tab flies an air taxi, the SAR service closes an area, a convoy reroutes.
// Each value is checked by the tests to pass validation, so the page never shows an invalid message.

const state: AgentState = {
  id: 'vtol-1',
  seq: 1200,
  t: 60,
  position: [-412.5, 233.1, 120],
  velocity: [18.2, -3.4, 0],
  attitude: [0, 0.02, -0.18],
  mode: 'waypoint',
  epoch: 1,
};

const quadState: AgentState = {
  id: 'sar-quad-1',
  seq: 88,
  t: 4.4,
  position: [310, -95.5, 45],
  velocity: [0, 0, 2.5],
  attitude: [0, 0, 1.5708],
  mode: 'takeoff',
  epoch: 1,
};

const announcement: AgentAnnouncement = {
  id: 'vtol-1',
  type: 'vtol',
  ownerId: 'tab-7f3a',
  ownerKind: 'tab',
  name: 'Air taxi 1',
  state: { id: 'vtol-1', seq: 0, t: 0, position: [-1500, 600, 0], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'landed' },
};

const waypointCommand: AgentCommand = {
  agentId: 'vtol-1',
  command: {
    kind: 'waypoints',
    waypoints: [
      [-1500, 600, 120],
      [-200, 150, 120],
      [650, -300, 80],
    ],
    speed: 25,
    tolerance: 10,
  },
  issuedBy: 'tab-7f3a',
  commandId: 'cmd-42',
};

/** One example of every command kind, in the order of the Command union. */
export const COMMAND_EXAMPLES: AgentCommand[] = [
  { agentId: 'vtol-1', command: { kind: 'hold', position: [0, 0, 100] }, issuedBy: 'tab-7f3a' },
  { agentId: 'vtol-1', command: { kind: 'takeoff', altitude: 120 }, issuedBy: 'tab-7f3a' },
  { agentId: 'vtol-1', command: { kind: 'land' }, issuedBy: 'tab-7f3a' },
  waypointCommand,
  { agentId: 'sar-quad-1', command: { kind: 'velocity', velocity: [3, -1.5, 0] }, issuedBy: 'sar-service' },
  { agentId: 'sar-quad-1', command: { kind: 'attitude', attitude: [0.05, 0, 1.2], climbRate: 0.5 }, issuedBy: 'operator-1' },
  { agentId: 'vtol-2', command: { kind: 'convoy', convoyId: 'convoy-bay' }, issuedBy: 'convoy-service' },
];

const removed: AgentRemoved = { id: 'vtol-1', reason: 'removed', by: 'tab-7f3a' };

const ownership: OwnershipChanged = {
  id: 'vtol-1',
  ownerId: 'worker-1',
  ownerKind: 'worker',
  epoch: 2,
  previousOwnerId: 'tab-7f3a',
  reason: 'owner-left',
};

const zone: NoFlyZone = {
  id: 'sar-zone-1',
  area: { kind: 'circle', center: { lat: 37.775, lon: -122.385 }, radius: 400 },
  floor: 0,
  ceiling: 300,
  active: true,
  reason: 'search and rescue in progress',
  issuedBy: 'sar-service',
};

const polygonZone: NoFlyZone = {
  id: 'stadium-tfr',
  area: {
    kind: 'polygon',
    points: [
      { lat: 37.7795, lon: -122.3905 },
      { lat: 37.7795, lon: -122.388 },
      { lat: 37.7776, lon: -122.388 },
      { lat: 37.7776, lon: -122.3905 },
    ],
  },
  floor: 0,
  ceiling: 900,
  active: true,
  reason: 'stadium event',
  issuedBy: 'operator-1',
};

const operation: SarOperation = {
  id: 'sar-1',
  name: 'Person in water, pier 30',
  area: { kind: 'circle', center: { lat: 37.775, lon: -122.385 }, radius: 400 },
  status: 'active',
  start: 1_797_163_200_000,
  units: ['sar-quad-1', 'sar-quad-2'],
  coverage: 0.35,
  issuedBy: 'sar-service',
};

const convoy: ConvoyPlan = {
  id: 'convoy-bay',
  leaderId: 'vtol-2',
  members: ['vtol-2', 'vtol-3', 'vtol-4'],
  nominalRoute: [
    [-1200, -800, 150],
    [0, 0, 150],
    [1500, 900, 150],
  ],
  route: [
    [-1200, -800, 150],
    [-300, -700, 150],
    [700, 300, 150],
    [1500, 900, 150],
  ],
  revision: 1,
  params: { beta: 0.8, sigma: 120, spacing: 40, minSeparation: 15 },
  speed: 30,
  status: 'rerouted',
  avoiding: ['sar-zone-1'],
};

const advisory: ConflictAdvisory = {
  issuedBy: 'cam-conflicts',
  t: 1_797_163_230_000,
  rpz: 30,
  hpz: 10,
  lookahead: 30,
  conflicts: [
    { a: 'east-3', b: 'north-3', tcpa: 12.4, dcpa: 14.1, tin: 10.2, tout: 14.6, loss: false },
    { a: 'quad-7', b: 'quad-8', tcpa: 0, dcpa: 22.5, tin: null, tout: null, loss: true },
  ],
  resolutions: [
    { agentId: 'east-3', velocity: [9.6, -1.8, 0], delta: [-0.4, -1.8, 0], against: ['north-3'] },
    { agentId: 'north-3', velocity: [1.8, 9.6, 0], delta: [1.8, -0.4, 0], against: ['east-3'] },
  ],
  resuming: ['east-1'],
};

const vertiport: Vertiport = {
  id: 'vp-ferry-building',
  name: 'Ferry Building (bay side)',
  position: { lat: 37.7956, lon: -122.3925, alt: 0 },
  pads: [
    { id: 'vp-ferry-building-pad-1', position: [-20, 0, 0], status: 'occupied', agentId: 'taxi-4', until: 1_797_163_290_000 },
    { id: 'vp-ferry-building-pad-2', position: [20, 0, 0], status: 'reserved', agentId: 'taxi-9', until: 1_797_163_260_000 },
  ],
  approachFix: [600, 0, 120],
  departureFix: [0, 600, 150],
  holding: { radius: 150, spacing: 30, levels: 6 },
  landingOccupancy: 90,
  departureOccupancy: 60,
  capacity: 96,
  status: 'open',
  queue: [
    { agentId: 'taxi-4', operation: 'landing', padId: 'vp-ferry-building-pad-1', start: 1_797_163_200_000, holding: false },
    { agentId: 'taxi-9', operation: 'landing', padId: 'vp-ferry-building-pad-2', start: 1_797_163_260_000, holding: true },
  ],
  policy: 'rolling-horizon',
  active: true,
  issuedBy: 'cam-vertiports',
};

const slotRequest: VertiportSlotRequest = {
  requestId: 'taxi-9-trip-3-landing',
  agentId: 'taxi-9',
  vertiportId: 'vp-ferry-building',
  operation: 'landing',
  eta: 1_797_163_225_000,
};

const slot: VertiportSlot = {
  requestId: 'taxi-9-trip-3-landing',
  agentId: 'taxi-9',
  vertiportId: 'vp-ferry-building',
  operation: 'landing',
  status: 'assigned',
  padId: 'vp-ferry-building-pad-2',
  start: 1_797_163_260_000,
  end: 1_797_163_350_000,
  eta: 1_797_163_225_000,
  delay: 35,
  holdLevel: 0,
  revision: 1,
  frozen: true,
  issuedBy: 'cam-vertiports',
};

const batch: AgentStateBatch = { states: [state, quadState] };

const hello: Hello = { protocolVersion: 1, ownerId: 'python-demo', ownerKind: 'external', name: 'Python demo' };
const workerHello: Hello = {
  protocolVersion: 1,
  ownerId: 'worker-1',
  ownerKind: 'worker',
  name: 'Headless worker',
  capacity: 2000,
  ownerToken: 'q8Yb1w0bXbq0R2yqkq6h1H8o3y1vUe6m2tQ3fXgk9rA',
};

const subscription: Subscription = { topics: ['AgentAnnouncement', 'AgentState', 'AgentRemoved', 'OwnershipChanged', 'NoFlyZone'] };
const batchedSubscription: Subscription = { topics: ['AgentState'], agentIds: ['vtol-1', 'sar-quad-1'], batched: true };
const regionSubscription: Subscription = {
  topics: ['AgentState'],
  encoding: 'compact',
  region: { kind: 'circle', center: [0, 0], radius: 5000, floor: 0, ceiling: 1000, focus: [0, 0, 100], fullRateWithin: 2000 },
};
const regionUpdate = { region: { kind: 'box' as const, min: [-2000, -2000, 0] as [number, number, number], max: [3000, 2500, 600] as [number, number, number] } };

const hubTime = 1_797_163_260_000;

const welcome: Welcome = {
  protocolVersion: 1,
  connectionId: 'b3JpZ2luLWNvbm4tMQ',
  world: DEFAULT_WORLD,
  hubTime,
  ownerToken: 'Zk3m0vQ9pW2rT6yB8nL1cX4hJ7dS5aE0uI3oP6qR9tU',
};

const snapshot: WorldSnapshot = {
  world: DEFAULT_WORLD,
  hubTime,
  agents: [{ announcement: { ...announcement, epoch: 1, handle: 1 }, state, command: waypointCommand.command, epoch: 1, handle: 1 }],
  handleSpace: 2_918_337_001,
  zones: [zone],
  convoys: [convoy],
  operations: [operation],
};

const release: ReleaseAgents = { ids: ['vtol-1'] };

// The frame of `batch` as a JSON connection gets it (vtol-1 is handle 1, sar-quad-1 handle 2).
const frame = { frame: encodeStateFrame(batch.states, (id) => (id === 'vtol-1' ? 1 : 2), 2_918_337_001, hubTime).toJSON() };

const adoption: AdoptAgents = {
  agents: [
    {
      announcement: { ...announcement, ownerId: 'worker-1', ownerKind: 'worker', epoch: 2 },
      state,
      command: waypointCommand.command,
      receivedAt: hubTime - 120,
    },
  ],
  reason: 'owner-left',
  hubTime,
};

const statesRefused = {
  method: 'PublishStates',
  reason: 'not-owner',
  message: "AgentStateBatch: states.3.id: agent 'vtol-1' is owned by 'tab-7f3a', not by 'python-demo' (2 of 10 states refused)",
  agentIds: ['vtol-1'],
};

/** Examples by schema name; the first of each list is the one the docs show in full. */
export const EXAMPLES: Record<string, readonly unknown[]> = {
  AgentAnnouncement: [announcement],
  AgentState: [state, quadState],
  AgentStateBatch: [batch],
  AgentCommand: [waypointCommand, ...COMMAND_EXAMPLES.filter((c) => c !== waypointCommand)],
  AgentRemoved: [removed, { id: 'vtol-9', reason: 'owner-left' }],
  OwnershipChanged: [ownership],
  NoFlyZone: [zone, polygonZone],
  SarOperation: [operation],
  ConvoyPlan: [convoy],
  ConflictAdvisory: [advisory],
  Vertiport: [vertiport],
  VertiportSlotRequest: [slotRequest, { ...slotRequest, cancel: true }],
  VertiportSlot: [slot, { requestId: slot.requestId, agentId: 'taxi-9', vertiportId: 'vp-ferry-building', operation: 'landing', status: 'cancelled', eta: slot.eta, revision: 2, frozen: true, reason: 'withdrawn by the requester', issuedBy: 'cam-vertiports' }],
  Hello: [hello, workerHello],
  Subscription: [subscription, batchedSubscription, regionSubscription],
  RegionUpdate: [regionUpdate, {}],
  AgentStateFrame: [frame],
  Welcome: [welcome],
  WorldSnapshot: [snapshot],
  AnnounceResult: [{ epoch: 1 }],
  ReleaseAgents: [release],
  AdoptAgents: [adoption],
  StatesRefused: [statesRefused, { method: 'PublishState', reason: 'invalid', message: 'AgentState: position.2: must be a finite number' }],
  HubTime: [hubTime],
  LeaseRequest: [{ kind: 'sar', id: 'sar-1', ttlMs: 5_000 }, { kind: 'convoy', id: 'convoy-1' }],
  LeaseRelease: [{ kind: 'sar', id: 'sar-1' }],
  LeaseResult: [{ held: true, holder: 'cam-services', ttlMs: 5_000 }, { held: false, holder: 'cam-services-2', ttlMs: 3_120 }],
};
