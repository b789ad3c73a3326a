import type { Vec3 } from '@cam/protocol';
import { inflate, type InflatedObstacle, type Obstacle } from './obstacles';
import { clipSegmentConvex, type P2 } from './plane';
import { arcLengths, pointAt, slice } from './route';
import { detour } from './visibility';

// Replanning a route around no-fly zones: every stretch of the route ahead that crosses an inflated zone is
// replaced by the shortest path around the zones (visibility graph over the inflated polygons) from a point a
// little before the stretch to a point a little after it; the rest of the route is kept.

export interface RerouteOptions {
  /** Safety buffer added around every zone, metres. */
  buffer: number;
  /** How far before and after a blocked stretch the detour leaves and rejoins the route, metres (default buffer). */
  approach?: number;
  /** Sides of the polygons that stand in for circles and rounded corners (default 24). */
  sides?: number;
  /** Plan only the route ahead of this arc length (the convoy's progress), metres (default 0). */
  fromS?: number;
}

export interface RerouteResult {
  /** The route to fly, starting at the point at `fromS`. Equal to the nominal remainder when nothing is in the way. */
  route: Vec3[];
  changed: boolean;
  /** Ids of the zones the route goes around. */
  avoiding: string[];
  /** True when the route's end lies inside a zone, so the route cannot avoid it entirely. */
  endBlocked: boolean;
}

interface Blocked {
  from: number;
  to: number;
  ids: Set<string>;
}

/** Stretches [s_in, s_out] of the route (by arc length) inside each inflated zone, merged when close. */
function blockedStretches(route: readonly Vec3[], lengths: number[], zones: readonly InflatedObstacle[], mergeGap: number): Blocked[] {
  const raw: Blocked[] = [];
  for (const zone of zones) {
    for (let i = 0; i < route.length - 1; i++) {
      const a = route[i];
      const b = route[i + 1];
      const zLow = Math.min(a[2], b[2]);
      const zHigh = Math.max(a[2], b[2]);
      if (zHigh < zone.floor || zLow > zone.ceiling) continue;
      const t = clipSegmentConvex([a[0], a[1]], [b[0], b[1]], zone.hull);
      const seg = lengths[i + 1] - lengths[i];
      if (!t || (t[1] - t[0]) * seg <= 1e-6) continue;
      raw.push({ from: lengths[i] + t[0] * seg, to: lengths[i] + t[1] * seg, ids: new Set([zone.id]) });
    }
  }
  raw.sort((x, y) => x.from - y.from);
  const merged: Blocked[] = [];
  for (const b of raw) {
    const last = merged[merged.length - 1];
    if (last && b.from <= last.to + mergeGap) {
      last.to = Math.max(last.to, b.to);
      for (const id of b.ids) last.ids.add(id);
    } else merged.push({ from: b.from, to: b.to, ids: new Set(b.ids) });
  }
  return merged;
}

/** Inflates the zones that reach the route's altitude band. Exposed for the services and tests. */
export function inflateZones(zones: readonly Obstacle[], buffer: number, sides = 24): InflatedObstacle[] {
  return zones.map((z) => {
    const inflated = inflate(z, buffer, sides);
    return { ...inflated, floor: z.floor - buffer, ceiling: z.ceiling + buffer };
  });
}

/**
 * Plans the route ahead around the zones. With no zone on the route ahead the nominal remainder comes back
 * unchanged (`changed: false`).
 */
export function reroute(nominal: readonly Vec3[], zones: readonly Obstacle[], options: RerouteOptions): RerouteResult {
  if (nominal.length < 2) throw new Error(`reroute: route needs at least 2 points, got ${nominal.length}`);
  const { buffer } = options;
  const approach = options.approach ?? buffer;
  const lengths = arcLengths(nominal);
  const total = lengths[lengths.length - 1];
  const fromS = Math.max(0, Math.min(total, options.fromS ?? 0));
  const inflated = inflateZones(zones, buffer, options.sides ?? 24);
  const stretches = blockedStretches(nominal, lengths, inflated, 2 * approach).filter((b) => b.to > fromS);
  if (stretches.length === 0) return { route: slice(nominal, fromS, total, lengths), changed: false, avoiding: [], endBlocked: false };

  const out: Vec3[] = [];
  const avoiding = new Set<string>();
  let cursor = fromS;
  let endBlocked = false;
  const push = (p: Vec3) => {
    const last = out[out.length - 1];
    if (!last || Math.hypot(p[0] - last[0], p[1] - last[1], p[2] - last[2]) > 1e-6) out.push(p);
  };
  for (const b of stretches) {
    const depart = Math.max(cursor, b.from - approach);
    const rejoin = Math.min(total, b.to + approach);
    if (b.to >= total - 1e-9) endBlocked = true;
    for (const p of slice(nominal, cursor, depart, lengths)) push(p);
    const a = pointAt(nominal, depart, lengths).point;
    const c = pointAt(nominal, rejoin, lengths).point;
    // Only zones at the detour's altitude matter; the detour flies from a's altitude to c's.
    const zLow = Math.min(a[2], c[2]);
    const zHigh = Math.max(a[2], c[2]);
    const hulls = inflated.filter((z) => !(zHigh < z.floor || zLow > z.ceiling)).map((z) => z.hull);
    const path = detour([a[0], a[1]] as P2, [c[0], c[1]] as P2, hulls);
    if (!path) throw new Error(`reroute: no path around zones ${[...b.ids].join(', ')}`);
    let run = 0;
    const pts = path.points;
    for (let k = 0; k < pts.length; k++) {
      if (k > 0) run += Math.hypot(pts[k][0] - pts[k - 1][0], pts[k][1] - pts[k - 1][1]);
      const f = path.length > 0 ? run / path.length : 1;
      push([pts[k][0], pts[k][1], a[2] + (c[2] - a[2]) * f]);
    }
    for (const id of b.ids) avoiding.add(id);
    cursor = rejoin;
  }
  for (const p of slice(nominal, cursor, total, lengths)) push(p);
  if (out.length < 2) out.push([...nominal[nominal.length - 1]] as Vec3);
  return { route: out, changed: true, avoiding: [...avoiding].sort(), endBlocked };
}
