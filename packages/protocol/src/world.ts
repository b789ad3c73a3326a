import { z } from 'zod';
import { GeoArea, GeoPoint, HubTime, Id, Vec3 } from './primitives';

// The world and its events: the scenario's origin, no-fly zones, SAR operations, convoy plans.

/**
 * The wind every owner flies its agents in (the field of @cam/sim's wind.ts): a pure function of
 * position and time, so owners with the same spec and the same time compute the same wind.
 */
export const WindSpec = z.object({
  steady: Vec3.describe('steady wind at refAltitude, m/s ENU'),
  refAltitude: z.number().positive().max(10_000).optional().describe('height of the steady value, metres (default 10)'),
  shear: z.number().min(0).max(1).optional().describe('power-law exponent of speed with height (default 0: the same at all heights)'),
  gusts: z.object({
    amplitude: z.number().min(0).max(50).describe('rms gust speed, m/s'),
    period: z.number().positive().max(3_600).optional().describe('typical gust period, seconds (default 8)'),
    wavelength: z.number().positive().max(100_000).optional().describe('typical gust wavelength, metres (default 400)'),
    modes: z.number().int().min(1).max(64).optional().describe('number of gust modes (default 6)'),
    seed: z.number().int().nonnegative().max(2 ** 32 - 1).describe('seed of the gust modes: the same seed gives the same gusts on every owner'),
  }).strict().optional().describe('seeded gusts (horizontal, moving waves); none by default'),
  epoch: HubTime.optional().describe('hub time at which the field\'s time is 0; owners start their simulation clock at (hub time - epoch), so gusts agree between owners. Absent: each owner counts from its own start (a steady or sheared wind does not depend on time)'),
}).strict().meta({ id: 'WindSpec', description: 'a wind field: steady, optionally sheared with height, plus seeded gusts' });
export type WindSpec = z.infer<typeof WindSpec>;

/** The world every client shares. Positions in states and commands are ENU metres around `origin`. */
export const WorldDescription = z.object({
  name: z.string().min(1).max(120).describe('display name of the world'),
  origin: GeoPoint.describe('geodetic origin of the local ENU frame'),
  wind: WindSpec.optional().describe('the wind every owner (tab, worker, runner) flies its agents in; absent: still air. Set when the hub starts'),
}).meta({ id: 'WorldDescription', description: 'the world every client shares; positions are ENU metres around its origin' });
export type WorldDescription = z.infer<typeof WorldDescription>;

/** Oracle Park, San Francisco: the default world origin. */
export const DEFAULT_WORLD: WorldDescription = {
  name: 'San Francisco waterfront',
  origin: { lat: 37.7786, lon: -122.3893, alt: 0 },
};

/** A moving hazard cell (storm cell): a disc drifting at a constant velocity until its lifetime ends. */
export const HazardCellMotion = z.object({
  center: GeoPoint.describe('centre of the cell at `at` (`alt` ignored: the cell spans the zone\'s floor to ceiling)'),
  velocity: Vec3.describe('drift, m/s ENU (the up component is ignored)'),
  radius: z.number().positive().max(50_000).describe('metres'),
  at: HubTime.describe('hub time at which the cell is at `center`'),
  until: HubTime.describe('hub time at which the cell ends'),
}).meta({ id: 'HazardCellMotion', description: 'a moving hazard cell: where it is at a time, its drift, radius and end' });
export type HazardCellMotion = z.infer<typeof HazardCellMotion>;

export const NoFlyZone = z.object({
  id: Id.describe('zone id; publishing the same id again replaces the zone'),
  area: GeoArea,
  floor: z.number().min(-500).max(20_000).default(0).describe('metres, ENU up'),
  ceiling: z.number().min(-500).max(20_000).default(1_000).describe('metres, ENU up'),
  active: z.boolean().describe('false lifts the zone'),
  reason: z.string().max(200).optional().describe('free text shown to users'),
  issuedBy: Id.optional().describe('owner id of the issuer'),
  cell: HazardCellMotion.optional().describe('weather service: the moving hazard cell this zone closes airspace for (the zone is the area it sweeps around the predicted encounter); viewers draw the cell where it is now'),
})
  .refine((zone) => zone.ceiling > zone.floor, { message: 'ceiling must be above floor', path: ['ceiling'] })
  .meta({ id: 'NoFlyZone', description: 'closed airspace: an area between floor and ceiling (ceiling must be above floor)' });
export type NoFlyZone = z.infer<typeof NoFlyZone>;

export const SarStatus = z.enum(['announced', 'active', 'ended']).meta({
  id: 'SarStatus',
  description: 'announced = planned; active = searching, airspace closed; ended = over, airspace reopened',
});

export const SarOperation = z.object({
  id: Id.describe('operation id; publishing the same id again updates the operation'),
  name: z.string().min(1).max(120).describe('display name'),
  area: GeoArea,
  status: SarStatus,
  start: z.number().nonnegative().optional().describe('window start, hub time in ms (default: now)'),
  end: z.number().nonnegative().optional().describe('window end, hub time in ms'),
  units: z.array(Id).max(64).optional().describe('agent ids of the SAR quadrotors tasked'),
  coverage: z.number().min(0).max(1).optional().describe('fraction of the area searched so far'),
  issuedBy: Id.optional().describe('owner id of the issuer'),
}).meta({ id: 'SarOperation', description: 'a search-and-rescue operation over an area' });
export type SarOperation = z.infer<typeof SarOperation>;

/** The connection graph zeta_ij of the N-convoy model (the paper's pre-configuration term). */
export const ConvoyGraph = z.discriminatedUnion('kind', [
  z.object({ kind: z.literal('all') }).describe('every member hears every other member (the default)'),
  z.object({ kind: z.literal('leader') }).describe('leader-follower: every member hears the leader only'),
  z.object({ kind: z.literal('chain') }).describe('each member hears the one ahead of it: the leader first, then the others in the order of members'),
  z.object({ kind: z.literal('nearest'), k: z.number().int().min(1).max(199).describe('how many') }).describe('each member hears its k nearest members (3-D distance, recomputed every step)'),
  z.object({
    kind: z.literal('edges'),
    edges: z.array(z.tuple([Id, Id])).max(40_000).describe('[from, to]: `to` hears `from` (zeta_to,from = 1); both must be members, `to` not the leader'),
  }).describe('an explicit list of directed edges'),
]).meta({ id: 'ConvoyGraph', description: 'who hears whom in a convoy (zeta_ij = 1 when j connects to i); the leader hears nobody' });
export type ConvoyGraph = z.infer<typeof ConvoyGraph>;

/** Parameters of the N-convoy model, named as in the paper. */
export const ConvoyParams = z.object({
  beta: z.number().nonnegative().describe('alignment (consensus) gain, 1/s'),
  sigma: z.number().positive().describe('support radius of phi, metres'),
  spacing: z.number().positive().describe('desired distance between neighbours, metres'),
  minSeparation: z.number().positive().describe('metres; members repel each other closer than this'),
  coupling: z
    .enum(['sum', 'mean'])
    .optional()
    .describe("consensus term: 'sum' = eq. (1) as written, beta * sum_j zeta_ij phi (v_j - v_i) with zeta_ij in {0, 1}; 'mean' (default) = the same sum divided by n_i, the connected members within sigma"),
  graph: ConvoyGraph.optional().describe("who hears whom (zeta_ij); default { kind: 'all' }"),
}).meta({ id: 'ConvoyParams', description: 'parameters of the N-convoy model, named as in the paper' });
export type ConvoyParams = z.infer<typeof ConvoyParams>;

/** Loss on a link: independent per state, or Gilbert-Elliott bursts (a two-state Markov chain per link). */
export const CommsLoss = z.discriminatedUnion('kind', [
  z.object({ kind: z.literal('independent'), p: z.number().min(0).max(1).describe('probability that a state is lost') }).strict(),
  z.object({
    kind: z.literal('gilbert-elliott'),
    p: z.number().min(0).max(1).describe('probability of going from the good state to the bad one, per state sent'),
    r: z.number().gt(0).max(1).describe('probability of going from the bad state back to the good one, per state sent'),
    lossGood: z.number().min(0).max(1).optional().describe('loss probability in the good state (default 0)'),
    lossBad: z.number().min(0).max(1).optional().describe('loss probability in the bad state (default 1): loss p/(p+r), mean burst 1/r'),
  }).strict(),
]).meta({ id: 'CommsLoss', description: 'how states are lost on a link' });
export type CommsLoss = z.infer<typeof CommsLoss>;

/**
 * What a link j -> i does to the neighbour states that reach agent i. Every field is optional; an
 * empty model is a perfect link (today's behaviour).
 */
export const CommsModel = z.object({
  delay: z.number().min(0).max(60).optional().describe('base delay, seconds'),
  jitter: z.number().min(0).max(60).optional().describe('extra delay, uniform in [0, jitter] seconds, drawn per state'),
  loss: CommsLoss.optional(),
  range: z.number().positive().optional().describe('metres: states from farther than this are not received (may differ from sigma)'),
  rate: z.number().positive().max(1_000).optional().describe('bandwidth: at most this many states per second per link (default: every step)'),
  noise: z.object({
    position: z.number().min(0).max(10_000).default(0).describe('standard deviation of Gaussian noise on received positions, metres'),
    velocity: z.number().min(0).max(1_000).default(0).describe('standard deviation of Gaussian noise on received velocities, m/s'),
  }).strict().optional(),
  predict: z.boolean().optional().describe('receiver extrapolates each state by its age (position + velocity x age); default false: used as sent'),
}).strict().meta({ id: 'CommsModel', description: 'delay, loss, range, rate limit and noise of a link j -> i' });
export type CommsModel = z.infer<typeof CommsModel>;

/** A convoy's communication model: one for every link, refined by the receiving agent's type. */
export const ConvoyComms = CommsModel.extend({
  seed: z.number().int().min(0).max(2 ** 32 - 1).optional().describe('seed of every link random source (default 1): the same seed gives the same trace on every host'),
  byType: z.object({ vtol: CommsModel.optional(), quadrotor: CommsModel.optional() }).strict().optional()
    .describe('per receiving vehicle type: fields given here replace the convoy-wide ones'),
}).strict().meta({ id: 'ConvoyComms', description: "a convoy's communication model: the links between its members" });
export type ConvoyComms = z.infer<typeof ConvoyComms>;

export const ConvoyPlan = z.object({
  id: Id.describe('convoy id; publishing the same id again replaces the plan'),
  leaderId: Id.describe('agent id of the leader'),
  members: z.array(Id).min(1).max(200).describe('agent ids, leader included'),
  nominalRoute: z.array(Vec3).min(2).max(1_000).describe('metres, local ENU'),
  route: z.array(Vec3).min(2).max(1_000).describe('route flown now (after any replan), metres, local ENU'),
  revision: z.number().int().nonnegative().describe('grows with each replan'),
  params: ConvoyParams,
  speed: z.number().positive().max(150).describe('cruise speed, metres per second'),
  status: z
    .enum(['forming', 'enroute', 'rerouted', 'arrived', 'disbanded'])
    .describe('forming = gathering at the start; enroute = flying the route; rerouted = flying a replanned route; arrived; disbanded'),
  avoiding: z.array(Id).optional().describe('ids of the zones the current route avoids'),
  comms: ConvoyComms.optional().describe('what the links between members do (default: perfect links)'),
}).meta({ id: 'ConvoyPlan', description: 'a convoy: members, leader, routes and N-convoy parameters' });
export type ConvoyPlan = z.infer<typeof ConvoyPlan>;
