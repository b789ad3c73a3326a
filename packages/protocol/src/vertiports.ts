import { z } from 'zod';
import { GeoPoint, HubTime, Id, Vec3 } from './primitives';

// Vertiports as infrastructure, and the slots that share their pads. A vertiport names a place on Earth
// (`position`, lat/lon); its pads and fixes are offsets from it in metres (east, north, up), so the same
// vertiport means the same place in any world. Times are hub times (ms); durations are seconds.

const seconds = (max: number) => z.number().positive().max(max);

export const PadStatus = z.enum(['free', 'reserved', 'occupied', 'closed']).meta({
  id: 'PadStatus',
  description: 'free = no slot due; reserved = the next slot is assigned (agentId, from `until` on it is occupied); occupied = a vehicle lands, stands or departs on it (until `until`); closed = takes no slots',
});
export type PadStatus = z.infer<typeof PadStatus>;

export const VertiportPad = z.object({
  id: Id.describe('pad id, unique within the vertiport'),
  position: Vec3.describe('offset of the pad centre from the vertiport position, metres [east, north, up]'),
  status: PadStatus,
  agentId: Id.optional().describe('occupied: the vehicle on the pad; reserved: the vehicle whose slot is next'),
  until: HubTime.optional().describe('occupied: when the pad is released; reserved: when the next slot starts'),
}).meta({ id: 'VertiportPad', description: 'one landing and take-off pad (FATO) of a vertiport' });
export type VertiportPad = z.infer<typeof VertiportPad>;

export const SlotOperation = z.enum(['landing', 'departure']).meta({ id: 'SlotOperation', description: 'what a slot is for' });
export type SlotOperation = z.infer<typeof SlotOperation>;

export const VertiportQueueEntry = z.object({
  agentId: Id.describe('the vehicle'),
  operation: SlotOperation,
  padId: Id.describe('the pad assigned'),
  start: HubTime.describe('slot start: the pad is the vehicle\'s from then'),
  holding: z.boolean().describe('true while the vehicle waits in the holding pattern at the approach fix'),
}).meta({ id: 'VertiportQueueEntry', description: 'a vehicle with an assigned slot that has not yet ended' });
export type VertiportQueueEntry = z.infer<typeof VertiportQueueEntry>;

export const HoldingPattern = z.object({
  radius: z.number().min(20).max(5_000).describe('radius of the circular hold around the approach fix, metres'),
  spacing: z.number().min(5).max(500).describe('vertical spacing of the stacked holding levels, metres (level k flies k * spacing above the fix)'),
  levels: z.number().int().min(1).max(50).describe('levels in the stack; more early arrivals than this wait at the last level'),
}).meta({ id: 'HoldingPattern', description: 'how early arrivals wait: circles around the approach fix, one level per waiting vehicle' });
export type HoldingPattern = z.infer<typeof HoldingPattern>;

export const Vertiport = z.object({
  id: Id.describe('vertiport id; publishing the same id again replaces it'),
  name: z.string().min(1).max(120).describe('display name'),
  position: GeoPoint.describe('reference point of the vertiport on Earth (`alt`: height of its deck above the world origin, default 0)'),
  pads: z.array(VertiportPad).min(1).max(64).describe('landing and take-off pads'),
  approachFix: Vec3.describe('where arrivals join the final approach: offset from the vertiport position, metres [east, north, up]'),
  departureFix: Vec3.describe('where departures leave the vertiport\'s airspace: offset from the vertiport position, metres'),
  holding: HoldingPattern,
  landingOccupancy: seconds(3_600).describe('seconds a landing holds its pad (final descent, touchdown, passengers out)'),
  departureOccupancy: seconds(3_600).describe('seconds a departure holds its pad (passengers in, lift-off, climb clear)'),
  capacity: z.number().positive().max(100_000).describe('operations (landings + departures) per hour the pads can carry: pads x 3600 / mean occupancy'),
  status: z.enum(['open', 'closed']).describe('closed: no new slots are assigned'),
  queue: z.array(VertiportQueueEntry).max(1_000).describe('vehicles with a slot not yet ended, by slot start'),
  policy: z.string().max(40).optional().describe('the scheduling policy assigning its slots (fcfs, rolling-horizon)'),
  active: z.boolean().describe('false removes the vertiport'),
  issuedBy: Id.optional().describe('owner id of the publisher (the hub sets it)'),
}).meta({ id: 'Vertiport', description: 'a vertiport: its pads with their status, approach and departure fixes, holding pattern, pad occupancy times, capacity and queue' });
export type Vertiport = z.infer<typeof Vertiport>;

export const VertiportSlotRequest = z.object({
  requestId: Id.describe('request id; the same id again updates the request (a new eta: a late arrival) or, with cancel, withdraws it'),
  agentId: Id.describe('the vehicle'),
  vertiportId: Id.describe('the vertiport'),
  operation: SlotOperation,
  eta: HubTime.describe('earliest time the vehicle can take the pad: landing = over the pad, departure = ready to lift off'),
  group: z.object({
    id: Id.describe('the group (a convoy id)'),
    size: z.number().int().min(1).max(50).describe('members in the group; the slots are assigned once all have asked'),
  }).optional().describe('vehicles arriving together (a convoy): they get consecutive slots'),
  cancel: z.boolean().optional().describe('true withdraws the request and frees its slot'),
  issuedBy: Id.optional().describe('owner id of the requester (the hub sets it)'),
}).meta({ id: 'VertiportSlotRequest', description: 'a vehicle asks for a pad at a vertiport for a landing or a departure' });
export type VertiportSlotRequest = z.infer<typeof VertiportSlotRequest>;

export const VertiportSlot = z.object({
  requestId: Id.describe('the request this answers'),
  agentId: Id.describe('the vehicle'),
  vertiportId: Id.describe('the vertiport'),
  operation: SlotOperation,
  status: z.enum(['assigned', 'cancelled', 'refused', 'completed']).describe('assigned (again on every revision); cancelled = withdrawn or freed; refused = cannot be served (reason); completed = the pad was released'),
  padId: Id.optional().describe('assigned: the pad'),
  start: HubTime.optional().describe('assigned: when the pad is the vehicle\'s'),
  end: HubTime.optional().describe('assigned: when it must have released the pad'),
  eta: HubTime.describe('the eta the slot was computed for'),
  delay: z.number().nonnegative().optional().describe('assigned: start - eta, seconds'),
  holdLevel: z.number().int().nonnegative().optional().describe('landing: the holding level to wait at if early (0 = the fix\'s altitude)'),
  revision: z.number().int().nonnegative().describe('grows each time this slot changes'),
  frozen: z.boolean().describe('true: this slot will not move any more (inside the scheduling horizon)'),
  reason: z.string().max(200).optional().describe('refused or cancelled: why'),
  issuedBy: Id.optional().describe('owner id of the vertiport service (the hub sets it)'),
}).meta({ id: 'VertiportSlot', description: 'the vertiport service\'s answer to a slot request: a pad and a time, revised until frozen' });
export type VertiportSlot = z.infer<typeof VertiportSlot>;

/** A vertiport's fixed description: what a service announces it from (status and queue come from the schedule). */
export interface VertiportSite {
  id: string;
  name: string;
  position: GeoPoint;
  pads: { id: string; position: Vec3 }[];
  approachFix: Vec3;
  departureFix: Vec3;
  holding: HoldingPattern;
  landingOccupancy: number;
  departureOccupancy: number;
}

// Three vertiports of the default world (San Francisco waterfront, origin at Oracle Park), at real places:
// the parking lot across McCovey Cove from the ballpark, the bay side of the Ferry Building, and the bay
// front at Mission Bay (by Chase Center). Pads 40 m apart; approach fixes 600 m out over the bay (east),
// 120 m up; departure fixes 600 m out the other way round the compass, 150 m up, so arrivals and departures
// do not meet head-on.
const site = (id: string, name: string, lat: number, lon: number, pads: number, approach: Vec3, departure: Vec3): VertiportSite => ({
  id,
  name,
  position: { lat, lon, alt: 0 },
  pads: Array.from({ length: pads }, (_, i) => ({ id: `${id}-pad-${i + 1}`, position: [(i - (pads - 1) / 2) * 40, 0, 0] as Vec3 })),
  approachFix: approach,
  departureFix: departure,
  holding: { radius: 150, spacing: 30, levels: 6 },
  landingOccupancy: 90,
  departureOccupancy: 60,
});

export const DEFAULT_VERTIPORTS: readonly VertiportSite[] = [
  site('vp-oracle-park', 'Oracle Park (Lot A, McCovey Cove)', 37.7763, -122.3878, 3, [600, 0, 120], [0, -600, 150]),
  site('vp-ferry-building', 'Ferry Building (bay side)', 37.7956, -122.3925, 2, [600, 0, 120], [0, 600, 150]),
  site('vp-mission-bay', 'Mission Bay (Bayfront Park)', 37.7693, -122.3852, 3, [600, 0, 120], [0, -600, 150]),
];
