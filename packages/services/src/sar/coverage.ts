import { circumscribe, type Shape } from '../geometry/obstacles';
import { convexHull, dist, distToSegment, type P2 } from '../geometry/plane';

// Search patterns that cover an area with a sensor of a given swath: parallel-track (lawnmower) strips split
// among several units, or an expanding square for a single unit (the two standard patterns of SAR manuals).

export interface CoverageOptions {
  /** Width of ground the sensor sees, metres: a point is searched when a unit passes within swath/2. */
  swath: number;
  /** How many units share the area. */
  units: number;
  /** Fraction of the swath that neighbouring tracks overlap (default 0.2), slack for tracking errors. */
  overlap?: number;
  /** Strip direction, radians from east; default: the direction that needs the fewest strips. */
  direction?: number;
  /** 'auto' (default): expanding square for one unit, parallel tracks otherwise. */
  pattern?: 'auto' | 'parallel' | 'expanding-square';
}

export interface CoveragePlan {
  pattern: 'parallel' | 'expanding-square';
  /** Distance between neighbouring tracks, metres (never more than the swath). */
  spacing: number;
  /** One track per unit, in unit order. */
  tracks: [number, number][][];
  /** Length of each unit's track, metres. */
  lengths: number[];
}

const rotate = (p: P2, a: number): [number, number] => [p[0] * Math.cos(a) - p[1] * Math.sin(a), p[0] * Math.sin(a) + p[1] * Math.cos(a)];

function polylineLength(pts: readonly P2[]): number {
  let s = 0;
  for (let i = 1; i < pts.length; i++) s += dist(pts[i - 1], pts[i]);
  return s;
}

/** A convex outline that contains the shape (circles: a fine circumscribed polygon). */
function outline(shape: Shape): [number, number][] {
  return shape.kind === 'circle' ? circumscribe(shape.center, shape.radius, 96) : convexHull(shape.points);
}

/** x-extent of the convex polygon within the horizontal band y0 <= y <= y1, or null when it misses. */
function bandExtent(poly: readonly P2[], y0: number, y1: number): [number, number] | null {
  let lo = Infinity;
  let hi = -Infinity;
  for (let i = 0; i < poly.length; i++) {
    const a = poly[i];
    const b = poly[(i + 1) % poly.length];
    if (a[1] >= y0 && a[1] <= y1) {
      lo = Math.min(lo, a[0]);
      hi = Math.max(hi, a[0]);
    }
    for (const y of [y0, y1]) {
      if ((a[1] - y) * (b[1] - y) < 0) {
        const x = a[0] + ((y - a[1]) / (b[1] - a[1])) * (b[0] - a[0]);
        lo = Math.min(lo, x);
        hi = Math.max(hi, x);
      }
    }
  }
  return lo <= hi ? [lo, hi] : null;
}

/** Direction of the strips that minimises the area's width across them (parallel to a hull edge). */
function bestDirection(hull: readonly P2[]): number {
  let best = 0;
  let bestWidth = Infinity;
  for (let i = 0; i < hull.length; i++) {
    const a = hull[i];
    const b = hull[(i + 1) % hull.length];
    const angle = Math.atan2(b[1] - a[1], b[0] - a[0]);
    const ys = hull.map((p) => rotate(p, -angle)[1]);
    const width = Math.max(...ys) - Math.min(...ys);
    if (width < bestWidth - 1e-6) {
      bestWidth = width;
      best = angle;
    }
  }
  return best;
}

/** One boustrophedon path over the whole area, strips along `direction`, and its strip spacing. */
export function lawnmower(shape: Shape, swath: number, overlap = 0.2, direction?: number, minStrips = 1): { path: [number, number][]; spacing: number } {
  const hull = outline(shape);
  const angle = direction ?? (shape.kind === 'circle' ? 0 : bestDirection(hull));
  const local = hull.map((p) => rotate(p, -angle));
  const ys = local.map((p) => p[1]);
  const minY = Math.min(...ys);
  const height = Math.max(...ys) - minY;
  const n = Math.max(minStrips, Math.ceil(height / (swath * (1 - overlap))));
  const spacing = height / n;
  const path: [number, number][] = [];
  for (let k = 0; k < n; k++) {
    const y = minY + spacing * (k + 0.5);
    // The strip spans the area's widest extent over its whole band, plus half a swath so turns happen outside.
    const ext = bandExtent(local, y - spacing / 2, y + spacing / 2) ?? [0, 0];
    const x0 = ext[0] - swath / 2;
    const x1 = ext[1] + swath / 2;
    const strip: [number, number][] = k % 2 === 0 ? [[x0, y], [x1, y]] : [[x1, y], [x0, y]];
    path.push(...strip);
  }
  return { path: path.map((p) => rotate(p, angle)), spacing };
}

/** Expanding square around the area's centre: legs of 1, 1, 2, 2, 3, 3, ... spacings until it spans the area. */
export function expandingSquare(shape: Shape, swath: number, overlap = 0.2): { path: [number, number][]; spacing: number } {
  const hull = outline(shape);
  const c: P2 = shape.kind === 'circle' ? shape.center : [hull.reduce((s, p) => s + p[0], 0) / hull.length, hull.reduce((s, p) => s + p[1], 0) / hull.length];
  const reach = Math.max(...hull.map((p) => Math.max(Math.abs(p[0] - c[0]), Math.abs(p[1] - c[1]))));
  const spacing = swath * (1 - overlap);
  const dirs: P2[] = [[1, 0], [0, 1], [-1, 0], [0, -1]];
  const path: [number, number][] = [[c[0], c[1]]];
  let x = c[0];
  let y = c[1];
  // Each ring of the square is `spacing` further out; stop once a full ring lies beyond the area's reach.
  for (let leg = 0; ; leg++) {
    const len = spacing * (Math.floor(leg / 2) + 1);
    const d = dirs[leg % 4];
    x += d[0] * len;
    y += d[1] * len;
    path.push([x, y]);
    if (len / 2 >= reach + spacing && leg % 2 === 1) break;
  }
  return { path, spacing };
}

/** Cuts a polyline into k consecutive pieces of equal length. */
export function splitPath(path: readonly P2[], k: number): [number, number][][] {
  const cum = [0];
  for (let i = 1; i < path.length; i++) cum.push(cum[i - 1] + dist(path[i - 1], path[i]));
  const total = cum[cum.length - 1];
  const at = (s: number): [number, number] => {
    let i = 0;
    while (i < path.length - 2 && cum[i + 1] < s) i++;
    const seg = cum[i + 1] - cum[i];
    const t = seg > 0 ? Math.max(0, Math.min(1, (s - cum[i]) / seg)) : 0;
    return [path[i][0] + (path[i + 1][0] - path[i][0]) * t, path[i][1] + (path[i + 1][1] - path[i][1]) * t];
  };
  const pieces: [number, number][][] = [];
  for (let u = 0; u < k; u++) {
    const a = (total * u) / k;
    const b = (total * (u + 1)) / k;
    const piece: [number, number][] = [at(a)];
    for (let i = 0; i < path.length; i++) if (cum[i] > a + 1e-9 && cum[i] < b - 1e-9) piece.push([path[i][0], path[i][1]]);
    piece.push(at(b));
    pieces.push(piece);
  }
  return pieces;
}

/** Plans the search: one track per unit, covering the whole area. */
export function planCoverage(shape: Shape, options: CoverageOptions): CoveragePlan {
  const { swath, units } = options;
  if (!(swath > 0)) throw new Error(`coverage: swath must be positive, got ${swath}`);
  if (!Number.isInteger(units) || units < 1) throw new Error(`coverage: units must be a positive integer, got ${units}`);
  const overlap = options.overlap ?? 0.2;
  if (!(overlap >= 0 && overlap < 0.9)) throw new Error(`coverage: overlap must be in [0, 0.9), got ${overlap}`);
  const pattern = options.pattern === 'expanding-square' || (options.pattern !== 'parallel' && units === 1) ? 'expanding-square' : 'parallel';
  const base = pattern === 'expanding-square' ? expandingSquare(shape, swath, overlap) : lawnmower(shape, swath, overlap, options.direction);
  const tracks = units === 1 ? [base.path] : splitPath(base.path, units);
  return { pattern, spacing: base.spacing, tracks, lengths: tracks.map(polylineLength) };
}

/** Distance from p to the nearest point of any track. */
export function distanceToTracks(p: P2, tracks: readonly (readonly P2[])[]): number {
  let d = Infinity;
  for (const t of tracks) for (let i = 0; i < t.length - 1; i++) d = Math.min(d, distToSegment(p, t[i], t[i + 1]));
  return d;
}
