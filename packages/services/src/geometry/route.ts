import type { Vec3 } from '@cam/protocol';

// Polylines in ENU with horizontal arc length: the convoy's routes.

/** Cumulative horizontal arc length at each vertex. */
export function arcLengths(route: readonly Vec3[]): number[] {
  const s = [0];
  for (let i = 1; i < route.length; i++) s.push(s[i - 1] + Math.hypot(route[i][0] - route[i - 1][0], route[i][1] - route[i - 1][1]));
  return s;
}

export function routeLength(route: readonly Vec3[]): number {
  const s = arcLengths(route);
  return s[s.length - 1];
}

/** The point at arc length s (clamped to the route), and the index of the segment holding it. */
export function pointAt(route: readonly Vec3[], s: number, lengths = arcLengths(route)): { point: Vec3; segment: number } {
  const total = lengths[lengths.length - 1];
  const x = Math.max(0, Math.min(total, s));
  let i = 0;
  while (i < route.length - 2 && lengths[i + 1] < x) i++;
  const seg = lengths[i + 1] - lengths[i];
  const t = seg > 0 ? (x - lengths[i]) / seg : 0;
  const a = route[i];
  const b = route[i + 1];
  return { point: [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t], segment: i };
}

/** Arc length of the point on the route nearest to p (horizontally), searching from `fromS` on. */
export function project(route: readonly Vec3[], p: readonly number[], fromS = 0, lengths = arcLengths(route)): number {
  let bestS = fromS;
  let bestD = Infinity;
  for (let i = 0; i < route.length - 1; i++) {
    if (lengths[i + 1] < fromS) continue;
    const a = route[i];
    const b = route[i + 1];
    const dx = b[0] - a[0];
    const dy = b[1] - a[1];
    const len2 = dx * dx + dy * dy;
    let t = len2 === 0 ? 0 : ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
    t = Math.max(0, Math.min(1, t));
    const s = Math.max(fromS, lengths[i] + t * Math.sqrt(len2));
    const q = pointAt(route, s, lengths).point;
    const d = Math.hypot(p[0] - q[0], p[1] - q[1]);
    if (d < bestD) {
      bestD = d;
      bestS = s;
    }
  }
  return bestS;
}

/** The part of the route between arc lengths a and b, endpoints included. */
export function slice(route: readonly Vec3[], a: number, b: number, lengths = arcLengths(route)): Vec3[] {
  const out: Vec3[] = [pointAt(route, a, lengths).point];
  for (let i = 0; i < route.length; i++) if (lengths[i] > a + 1e-9 && lengths[i] < b - 1e-9) out.push([...route[i]] as Vec3);
  const end = pointAt(route, b, lengths).point;
  const last = out[out.length - 1];
  if (Math.hypot(end[0] - last[0], end[1] - last[1], end[2] - last[2]) > 1e-9) out.push(end);
  return out;
}

/** Samples the route every `step` metres (horizontal), both ends included. */
export function sample(route: readonly Vec3[], step: number): Vec3[] {
  const lengths = arcLengths(route);
  const total = lengths[lengths.length - 1];
  const n = Math.max(1, Math.ceil(total / step));
  const out: Vec3[] = [];
  for (let k = 0; k <= n; k++) out.push(pointAt(route, (total * k) / n, lengths).point);
  return out;
}
