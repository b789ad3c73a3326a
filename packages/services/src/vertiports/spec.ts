import { z } from 'zod';
import { DEFAULT_VERTIPORTS, GeoPoint, HoldingPattern, Id, Vec3, type VertiportSite } from '@cam/protocol';

// A scenario's `vertiports` section: which vertiports, the scheduling policy, and the air-taxi fleet that
// flies trips between them with seeded demand.

const Range = (max: number, what: string) =>
  z.tuple([z.number().nonnegative().max(max), z.number().nonnegative().max(max)])
    .refine(([a, b]) => a <= b, { message: 'min must not exceed max' })
    .describe(`[min, max] ${what}`);

export const VertiportSiteSpec = z.object({
  id: Id,
  name: z.string().min(1).max(120),
  position: GeoPoint,
  pads: z.array(z.object({ id: Id, position: Vec3.describe('offset from position, metres') }).strict()).min(1).max(64),
  approachFix: Vec3,
  departureFix: Vec3,
  holding: HoldingPattern,
  landingOccupancy: z.number().positive().max(3_600),
  departureOccupancy: z.number().positive().max(3_600),
}).strict();

export const FleetSpec = z.object({
  taxis: z.number().int().min(1).max(500).describe('air taxis, parked at the vertiports in turn at the start'),
  turnaround: Range(7_200, 'seconds from a landing to the next passengers being ready').default([120, 420]),
  lead: Range(3_600, 'seconds ahead of the passengers\' time at which the departure slot is asked for').default([0, 300]),
  firstWithin: z.number().nonnegative().max(7_200).default(300).describe('first passengers ready within this many seconds of the start'),
  cruiseSpeed: z.number().positive().max(75).default(40).describe('m/s between vertiports'),
  approachSpeed: z.number().positive().max(40).default(20).describe('m/s on the holding pattern and the final approach'),
  dwell: z.number().nonnegative().max(600).default(10).describe('seconds on the pad after touchdown'),
  lateAfter: z.number().positive().max(600).default(15).describe('a taxi predicted this many seconds past its slot start asks again'),
}).strict();

export const VertiportsSpec = z.object({
  policy: z.enum(['fcfs', 'rolling-horizon']).default('rolling-horizon').describe('slot scheduling policy'),
  horizon: z.number().positive().max(3_600).default(120).describe('rolling horizon: seconds before its start at which a slot freezes'),
  window: z.number().int().min(1).max(10).default(8).describe('rolling horizon: open requests searched per re-sequencing'),
  maxShift: z.number().int().min(0).max(4).default(2).describe('rolling horizon: positions a request may move from eta order'),
  sites: z.array(VertiportSiteSpec).min(1).max(50).optional().describe('default: the three vertiports of the default world'),
  fleet: FleetSpec.optional(),
  padRadius: z.number().positive().max(100).default(15).describe('pad conflicts: metres around a pad centre'),
  padHeight: z.number().positive().max(100).default(15).describe('pad conflicts: metres above the pad'),
}).strict();
export type VertiportsSpec = z.infer<typeof VertiportsSpec>;

export function specSites(spec: VertiportsSpec): VertiportSite[] {
  return spec.sites ? spec.sites.map((s) => ({ ...s, position: { ...s.position } })) : DEFAULT_VERTIPORTS.map((s) => ({ ...s }));
}
