import { z } from 'zod';
import { VertiportsSpec } from '../vertiports/spec';
import { Command, ConvoyComms, ConvoyParams, FlightMode, GeoArea, GeoPoint, Id, NoFlyZone, Vec3, VehicleType } from '@cam/protocol';

// The scenario file (JSON or YAML): world, agents, convoys, services, timed events, duration and seed.
// Units: metres (local ENU around world.origin), seconds of simulation time, degrees for lat/lon.

const Seconds = z.number().nonnegative().describe('seconds of simulation time');

/** A place: ENU metres [east, north, up], or a geographic point. */
export const Place = z.union([Vec3, GeoPoint]).describe('[east, north, up] metres, or { lat, lon, alt }');
export type Place = z.infer<typeof Place>;

export const AgentSpec = z.object({
  id: Id,
  type: VehicleType,
  name: z.string().min(1).max(80).optional(),
  position: Place,
  velocity: Vec3.optional(),
  yaw: z.number().optional().describe('radians, 0 = east, counter-clockwise'),
  mode: FlightMode.optional(),
  command: Command.optional().describe('command given at t = 0'),
}).strict();
export type AgentSpec = z.infer<typeof AgentSpec>;

/** Extra agents in traffic around the scenario, placed and routed from the scenario's seed. */
export const TrafficSpec = z.object({
  count: z.number().int().min(0).max(100_000),
  type: VehicleType.default('quadrotor'),
  /** Agents start and fly within this distance of `center`, metres. */
  radius: z.number().positive().max(50_000).default(4_000),
  center: Place.default([0, 0, 0]),
  altitude: z.tuple([z.number(), z.number()]).default([100, 250]).describe('[min, max] metres, ENU up'),
  waypoints: z.number().int().min(1).max(50).default(4),
}).strict();
export type TrafficSpec = z.infer<typeof TrafficSpec>;

export const ConvoySpec = z.object({
  id: Id,
  leader: Id,
  members: z.array(Id).min(1).max(200).describe('agent ids, leader included'),
  route: z.array(Place).min(2).max(1_000),
  speed: z.number().positive().max(150).describe('cruise speed, metres per second'),
  params: ConvoyParams.partial().optional(),
  /** The links between this convoy's members; fields given here replace the scenario's `comms`. */
  comms: ConvoyComms.optional(),
  /** Report the convoy as arrived once the leader is this close to the route's end, metres. */
  arrivalRadius: z.number().positive().default(100),
}).strict();
export type ConvoySpec = z.infer<typeof ConvoySpec>;

export const ConvoyServiceSpec = z.object({
  /** Safety buffer around every zone, metres; should exceed the convoy's radius. */
  buffer: z.number().nonnegative().max(10_000).default(200),
  /** Distance before and after a zone where the detour leaves and rejoins the route, metres. */
  approach: z.number().nonnegative().max(10_000).optional(),
  /** Return to the nominal route when the zones it avoided are lifted. */
  returnToNominal: z.boolean().default(true),
}).strict();

export const SarServiceSpec = z.object({
  /** Sensor swath, metres: ground within swath/2 of a unit is searched. */
  swath: z.number().positive().max(2_000).default(40),
  overlap: z.number().min(0).max(0.8).default(0.2),
  /** Search altitude of the first unit, metres; each further unit flies `altitudeStep` higher. */
  altitude: z.number().positive().max(3_000).default(60),
  altitudeStep: z.number().min(0).max(100).default(10),
  speed: z.number().positive().max(150).default(10),
  /** Existing agents the service tasks, in order. */
  units: z.array(Id).max(64).default([]),
  /** Or spawn this many quadrotors at `base` when an operation starts (when `units` is empty). */
  spawn: z.object({ count: z.number().int().min(1).max(64), base: Place }).strict().optional(),
  /** Zone around the operation's area for other traffic: area radius + margin, metres. */
  zoneMargin: z.number().min(0).max(5_000).default(0),
  floor: z.number().default(0),
  ceiling: z.number().default(1_000),
  /** Publish coverage progress this often, seconds. */
  reportEvery: z.number().positive().default(5),
}).strict();

/** Conflict detection (state-based) and resolution (MVP); see services/conflicts.ts. */
export const ConflictServiceSpec = z.object({
  rpz: z.number().positive().max(10_000).default(30).describe('protected zone radius, metres'),
  hpz: z.number().positive().max(1_000).default(10).describe('protected zone half-height, metres'),
  lookahead: z.number().positive().max(600).default(30).describe('projection horizon, seconds'),
  resolve: z.enum(['off', 'horizontal', 'vertical', 'both']).default('horizontal').describe('off = detect and advise only'),
  types: z.array(VehicleType).default(['quadrotor', 'vtol']).describe('vehicle types that resolve (opt in by type)'),
  agents: z.array(Id).max(100_000).default([]).describe('agents that resolve whatever their type (opt in by id)'),
  resofach: z.number().min(1).max(3).default(1.1).describe('horizontal zone enlargement the resolution aims at'),
  resofacv: z.number().min(1).max(3).default(1.1).describe('vertical zone enlargement the resolution aims at'),
  period: z.number().positive().max(60).default(1).describe('detection cycle, seconds'),
}).strict();
export type ConflictServiceSpec = z.infer<typeof ConflictServiceSpec>;

export const ServicesSpec = z.object({
  convoy: ConvoyServiceSpec.default(ConvoyServiceSpec.parse({})),
  sar: SarServiceSpec.default(SarServiceSpec.parse({})),
  conflicts: ConflictServiceSpec.optional(),
}).strict();

/** A SAR operation announced by an operator: a circle (centre, radius) or any GeoArea, and a time window. */
export const SarEvent = z.object({
  id: Id,
  name: z.string().min(1).max(120).optional(),
  center: GeoPoint.optional(),
  radius: z.number().positive().max(50_000).optional().describe('metres'),
  area: GeoArea.optional(),
  minutes: z.number().positive().max(24 * 60).default(15).describe('length of the window'),
}).strict().refine((e) => e.area !== undefined || (e.center !== undefined && e.radius !== undefined), {
  message: 'give either area, or center and radius',
  path: ['area'],
});

export const ScenarioEvent = z.object({
  at: Seconds,
  sar: SarEvent.optional(),
  zone: NoFlyZone.optional(),
  liftZone: Id.optional().describe('id of a zone to lift'),
  command: z.object({ agent: Id, command: Command }).strict().optional(),
}).strict().refine((e) => [e.sar, e.zone, e.liftZone, e.command].filter((x) => x !== undefined).length === 1, {
  message: 'an event needs exactly one of sar, zone, liftZone, command',
});
export type ScenarioEvent = z.infer<typeof ScenarioEvent>;

/** Wind (see @cam/sim wind.ts): every owner flies in the same field. */
export const WindSpecSchema = z.object({
  steady: Vec3.describe('steady wind at refAltitude, m/s ENU'),
  refAltitude: z.number().positive().max(10_000).optional().describe('height of the steady value, metres (default 10)'),
  shear: z.number().min(0).max(1).optional().describe('power-law exponent of speed with height (default 0)'),
  gusts: z.object({
    amplitude: z.number().min(0).max(50).describe('rms gust speed, m/s'),
    period: z.number().positive().max(3_600).optional(),
    wavelength: z.number().positive().max(100_000).optional(),
    modes: z.number().int().min(1).max(64).optional(),
    seed: z.number().int().nonnegative().max(2 ** 32 - 1),
  }).strict().optional(),
}).strict();

export const HazardCellSpec = z.object({
  id: Id,
  center: Place.describe('centre when the cell appears'),
  velocity: z.tuple([z.number(), z.number()]).describe('drift, m/s east and north'),
  radius: z.number().positive().max(50_000).describe('metres'),
  floor: z.number().default(0),
  ceiling: z.number().default(1_000),
  start: Seconds.describe('when the cell appears'),
  lifetime: z.number().positive().max(24 * 3600).describe('seconds'),
}).strict();

export const WeatherSpec = z.object({
  wind: WindSpecSchema.optional(),
  cells: z.array(HazardCellSpec).max(100).default([]),
  /** Half-width of the time window closed around a cell's predicted encounter with a convoy, seconds. */
  margin: z.number().positive().max(3_600).default(90),
  /** false: the naive baseline that closes only where a cell is now, moved every 5 s. */
  predict: z.boolean().default(true),
}).strict();
export type WeatherSpec = z.infer<typeof WeatherSpec>;

/** What the seed changes besides traffic: seeded scatter of the agents' start points and of the events' times. */
export const VariationSpec = z.object({
  position: z.number().nonnegative().max(10_000).default(0).describe('each agent starts up to this many metres from its given position (horizontal, uniform in a disc)'),
  eventTime: z.number().nonnegative().max(3_600).default(0).describe('each event happens up to this many seconds earlier or later (uniform, kept within the run)'),
}).strict();
export type VariationSpec = z.infer<typeof VariationSpec>;

export const Scenario = z.object({
  name: z.string().min(1).max(120),
  description: z.string().max(2_000).optional(),
  seed: z.number().int().nonnegative().max(2 ** 32 - 1),
  duration: z.number().positive().max(24 * 3600).describe('seconds'),
  dt: z.number().positive().max(0.1).default(0.02).describe('simulation step, seconds'),
  world: z.object({ name: z.string().min(1).max(120).default('scenario'), origin: GeoPoint }).strict(),
  agents: z.array(AgentSpec).max(100_000).default([]),
  traffic: TrafficSpec.optional(),
  variation: VariationSpec.optional(),
  convoys: z.array(ConvoySpec).max(100).default([]),
  /** The links between convoy members, for every convoy (absent: perfect links). Seed default: the scenario's. */
  comms: ConvoyComms.optional(),
  services: ServicesSpec.default(ServicesSpec.parse({})),
  weather: WeatherSpec.optional(),
  vertiports: VertiportsSpec.optional(),
  events: z.array(ScenarioEvent).max(10_000).default([]),
  report: z.object({
    /** Sampling rate of the report's metrics, Hz. */
    sampleHz: z.number().positive().max(50).default(10),
    /** Loss of separation: two agents closer than this, metres (3-D). */
    separation: z.number().positive().default(10),
    /** Samples kept in each time series of the report. */
    seriesPoints: z.number().int().min(2).max(10_000).default(60),
  }).strict().default({ sampleHz: 10, separation: 10, seriesPoints: 60 }),
}).strict();
export type Scenario = z.infer<typeof Scenario>;
export type ScenarioInput = z.input<typeof Scenario>;

/**
 * The communication model of one convoy: the scenario's, with the convoy's fields (and each vehicle
 * type's) replacing it, seeded by the scenario's seed unless a seed is given. Undefined: perfect links.
 */
export function convoyComms(scenario: Pick<Scenario, 'comms' | 'seed'>, convoy: Pick<ConvoySpec, 'comms'>): ConvoyComms | undefined {
  const a = scenario.comms;
  const b = convoy.comms;
  if (!a && !b) return undefined;
  const byType: NonNullable<ConvoyComms['byType']> = {};
  for (const type of ['vtol', 'quadrotor'] as const) {
    const t = a?.byType?.[type] || b?.byType?.[type] ? { ...a?.byType?.[type], ...b?.byType?.[type] } : undefined;
    if (t) byType[type] = t;
  }
  const { byType: _a, ...baseA } = a ?? {};
  const { byType: _b, ...baseB } = b ?? {};
  const merged: ConvoyComms = { ...baseA, ...baseB, seed: b?.seed ?? a?.seed ?? scenario.seed };
  if (Object.keys(byType).length > 0) merged.byType = byType;
  return merged;
}
