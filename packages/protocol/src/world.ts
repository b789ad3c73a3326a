import { z } from 'zod';
import { GeoArea, GeoPoint, Id, Vec3 } from './primitives';

// The world and its events: the scenario's origin, no-fly zones, SAR operations, convoy plans.

/** The world every client shares. Positions in states and commands are ENU metres around `origin`. */
export const WorldDescription = z.object({
  name: z.string().min(1).max(120),
  origin: GeoPoint.describe('geodetic origin of the local ENU frame'),
});
export type WorldDescription = z.infer<typeof WorldDescription>;

/** Oracle Park, San Francisco: the default world origin. */
export const DEFAULT_WORLD: WorldDescription = {
  name: 'San Francisco waterfront',
  origin: { lat: 37.7786, lon: -122.3893, alt: 0 },
};

export const NoFlyZone = z.object({
  id: Id,
  area: GeoArea,
  floor: z.number().min(-500).max(20_000).default(0).describe('metres, ENU up'),
  ceiling: z.number().min(-500).max(20_000).default(1_000).describe('metres, ENU up'),
  active: z.boolean().describe('false lifts the zone'),
  reason: z.string().max(200).optional(),
  issuedBy: Id.optional(),
}).refine((zone) => zone.ceiling > zone.floor, { message: 'ceiling must be above floor', path: ['ceiling'] });
export type NoFlyZone = z.infer<typeof NoFlyZone>;

export const SarStatus = z.enum(['announced', 'active', 'ended']);

export const SarOperation = z.object({
  id: Id,
  name: z.string().min(1).max(120),
  area: GeoArea,
  status: SarStatus,
  start: z.number().nonnegative().optional().describe('window start, hub time in ms (default: now)'),
  end: z.number().nonnegative().optional().describe('window end, hub time in ms'),
  units: z.array(Id).max(64).optional().describe('agent ids of the SAR quadrotors tasked'),
  coverage: z.number().min(0).max(1).optional().describe('fraction of the area searched so far'),
  issuedBy: Id.optional(),
});
export type SarOperation = z.infer<typeof SarOperation>;

/** Parameters of the N-convoy model, named as in the paper. */
export const ConvoyParams = z.object({
  beta: z.number().nonnegative().describe('alignment (consensus) gain, 1/s'),
  sigma: z.number().positive().describe('support radius of phi, metres'),
  spacing: z.number().positive().describe('desired distance between neighbours, metres'),
  minSeparation: z.number().positive().describe('metres'),
});
export type ConvoyParams = z.infer<typeof ConvoyParams>;

export const ConvoyPlan = z.object({
  id: Id,
  leaderId: Id,
  members: z.array(Id).min(1).max(200).describe('agent ids, leader included'),
  nominalRoute: z.array(Vec3).min(2).max(1_000).describe('metres, local ENU'),
  route: z.array(Vec3).min(2).max(1_000).describe('route flown now (after any replan), metres, local ENU'),
  revision: z.number().int().nonnegative().describe('grows with each replan'),
  params: ConvoyParams,
  speed: z.number().positive().max(150).describe('cruise speed, metres per second'),
  status: z.enum(['forming', 'enroute', 'rerouted', 'arrived', 'disbanded']),
  avoiding: z.array(Id).optional().describe('ids of the zones the current route avoids'),
});
export type ConvoyPlan = z.infer<typeof ConvoyPlan>;
