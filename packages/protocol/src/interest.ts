import { z } from 'zod';
import { MAX_ALTITUDE_M, MAX_HORIZONTAL_M, MIN_ALTITUDE_M, Position } from './primitives';

// Interest management: a subscription may name a region of the world (ENU metres). States of agents
// inside it arrive at full rate within `fullRateWithin` metres of `focus`, at FAR_RATE_HZ beyond, and
// not at all outside. The hub decides by cells of a uniform grid (REGION_CELL_M across,
// REGION_LAYER_M high): an agent's state reaches a subscriber when the agent's cell meets the region
// (and, for the full rate, when the cell comes within `fullRateWithin` of the focus), so a subscriber
// may also get agents up to one cell outside its region: that is the margin.

/** Horizontal size of the hub's grid cells, metres. */
export const REGION_CELL_M = 1_000;
/** Vertical size of the hub's grid cells, metres. */
export const REGION_LAYER_M = 200;
/** Rate of states beyond `fullRateWithin`: the first state of each agent in every 1/FAR_RATE_HZ s of hub time. */
export const FAR_RATE_HZ = 1;
/** A region may cover at most this many grid cells. */
export const MAX_REGION_CELLS = 100_000;

const metres = (what: string) => z.number().min(-MAX_HORIZONTAL_M).max(MAX_HORIZONTAL_M).describe(what);
const altitude = (what: string) => z.number().min(MIN_ALTITUDE_M).max(MAX_ALTITUDE_M).describe(what);

const detail = {
  focus: Position.optional().describe('where the full rate is centred (the camera target), ENU metres; default the centre of the region'),
  fullRateWithin: z.number().nonnegative().max(2 * MAX_HORIZONTAL_M).optional().describe('metres from `focus` within which states arrive at full rate; beyond, at FAR_RATE_HZ (1 Hz). Default: the whole region at full rate'),
};

export const Region = z
  .discriminatedUnion('kind', [
    z.object({
      kind: z.literal('box'),
      min: Position.describe('[east, north, up] of the lowest corner, ENU metres'),
      max: Position.describe('[east, north, up] of the highest corner, ENU metres; each component at least that of `min`'),
      ...detail,
    }),
    z.object({
      kind: z.literal('circle'),
      center: z.tuple([metres('east'), metres('north')]).describe('[east, north] of the centre, ENU metres'),
      radius: z.number().positive().max(MAX_HORIZONTAL_M).describe('metres'),
      floor: altitude('lowest up, metres (ENU); default -500').optional(),
      ceiling: altitude('highest up, metres (ENU); default 100000').optional(),
      ...detail,
    }),
  ])
  .superRefine((r, ctx) => {
    if (r.kind === 'box') {
      for (let k = 0; k < 3; k++) {
        if (r.max[k] < r.min[k]) ctx.addIssue({ code: 'custom', path: ['max', k], message: `must be at least min[${k}] (${r.min[k]})` });
      }
    } else if ((r.ceiling ?? MAX_ALTITUDE_M) < (r.floor ?? MIN_ALTITUDE_M)) {
      ctx.addIssue({ code: 'custom', path: ['ceiling'], message: `must be at least floor (${r.floor})` });
    }
  })
  .meta({ id: 'Region', description: 'a part of the world, ENU metres: a box (kind "box": min, max) or a vertical cylinder (kind "circle": center, radius, floor, ceiling), with an optional level of detail (focus, fullRateWithin)' });
export type Region = z.infer<typeof Region>;

/** Hub method UpdateRegion: moves the region of the connection's state subscription. */
export const RegionUpdate = z
  .object({
    region: Region.nullish().describe('the new region; absent (or null) for the whole world'),
  })
  .meta({ id: 'RegionUpdate', description: "moves the region of the caller's state subscription; agents that come into it arrive with their latest state at once" });
export type RegionUpdate = z.infer<typeof RegionUpdate>;
