import type { Vec3 } from '@cam/protocol';

// Route following for a convoy leader: pure pursuit of a carrot a lookahead distance ahead of the
// vehicle's projection on the polyline, slowing to stop at the route's end.

/** Which segment of the route the vehicle is on (segment i joins route[i] and route[i + 1]). */
export interface RouteProgress {
  segment: number;
}

/** The segment nearest to `p`: where a new owner (or a rerouted leader) picks the route up. */
export function nearestSegment(route: readonly Vec3[], p: ArrayLike<number>): number {
  let best = 0;
  let bestD = Infinity;
  for (let i = 0; i + 1 < route.length; i++) {
    const d = distanceToSegment(route[i], route[i + 1], p);
    if (d < bestD) {
      bestD = d;
      best = i;
    }
  }
  return best;
}

function projectT(a: Vec3, b: Vec3, p: ArrayLike<number>): number {
  const ex = b[0] - a[0];
  const ey = b[1] - a[1];
  const ez = b[2] - a[2];
  const len2 = ex * ex + ey * ey + ez * ez;
  if (len2 === 0) return 1;
  const t = ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey + (p[2] - a[2]) * ez) / len2;
  return t < 0 ? 0 : t > 1 ? 1 : t;
}

/** Distance from `p` to the segment a-b, metres. */
export function distanceToSegment(a: Vec3, b: Vec3, p: ArrayLike<number>): number {
  const t = projectT(a, b, p);
  return Math.hypot(a[0] + t * (b[0] - a[0]) - p[0], a[1] + t * (b[1] - a[1]) - p[1], a[2] + t * (b[2] - a[2]) - p[2]);
}

/** Distance from `p` to the route polyline, metres. */
export function distanceToRoute(route: readonly Vec3[], p: ArrayLike<number>): number {
  let best = Infinity;
  for (let i = 0; i + 1 < route.length; i++) best = Math.min(best, distanceToSegment(route[i], route[i + 1], p));
  return best;
}

const segLen = (a: Vec3, b: Vec3): number => Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);

/**
 * Desired velocity along the route at `speed`, written to out[0..2]. Advances `progress`.
 * `decel` is the braking used to stop at the end. Returns the distance left along the route.
 */
export function routeVelocity(
  route: readonly Vec3[],
  progress: RouteProgress,
  p: ArrayLike<number>,
  speed: number,
  lookahead: number,
  decel: number,
  out: Float64Array | number[],
): number {
  const last = route.length - 2;
  let seg = Math.min(Math.max(progress.segment, 0), last);
  // Move on while the projection has reached the end of the current segment.
  while (seg < last && projectT(route[seg], route[seg + 1], p) >= 1) seg++;
  // Also move on when the next segment is nearer (cut corners on the inside).
  while (seg < last && distanceToSegment(route[seg + 1], route[seg + 2], p) < distanceToSegment(route[seg], route[seg + 1], p)) seg++;
  progress.segment = seg;

  const a = route[seg];
  const b = route[seg + 1];
  const t = projectT(a, b, p);
  let remaining = (1 - t) * segLen(a, b);
  for (let i = seg + 1; i <= last; i++) remaining += segLen(route[i], route[i + 1]);

  // The carrot: `lookahead` metres further along the route from the projection.
  let s = t * segLen(a, b) + lookahead;
  let i = seg;
  while (i <= last && s > segLen(route[i], route[i + 1])) {
    s -= segLen(route[i], route[i + 1]);
    i++;
  }
  let cx: number;
  let cy: number;
  let cz: number;
  if (i > last) {
    const end = route[last + 1];
    cx = end[0];
    cy = end[1];
    cz = end[2];
  } else {
    const u = route[i];
    const w = route[i + 1];
    const l = segLen(u, w);
    const f = l > 0 ? s / l : 1;
    cx = u[0] + f * (w[0] - u[0]);
    cy = u[1] + f * (w[1] - u[1]);
    cz = u[2] + f * (w[2] - u[2]);
  }
  const dx = cx - p[0];
  const dy = cy - p[1];
  const dz = cz - p[2];
  const d = Math.hypot(dx, dy, dz);
  // Near the end the carrot is the end point itself: brake on the straight-line distance to it, so a
  // vehicle pushed off to the side of the end comes back instead of idling there.
  const toGo = i > last ? Math.max(remaining, d) : remaining;
  const v = Math.min(speed, Math.sqrt(2 * decel * toGo), 0.5 * toGo);
  if (d < 1e-9) {
    out[0] = 0;
    out[1] = 0;
    out[2] = 0;
  } else {
    out[0] = (dx / d) * v;
    out[1] = (dy / d) * v;
    out[2] = (dz / d) * v;
  }
  return remaining;
}
