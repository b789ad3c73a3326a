import { convexHull, distToBoundary, pointInPolygon, signedArea, type P2 } from './plane';

// Obstacles in the local ENU plane and their inflation by a safety buffer into convex polygons the planner
// routes around. Inflation always over-approximates: a path outside the inflated polygon is at least `buffer`
// metres from the zone.

export type Shape =
  | { kind: 'circle'; center: P2; radius: number }
  | { kind: 'polygon'; points: readonly P2[] };

/** A no-fly volume in ENU metres: a horizontal shape between floor and ceiling (ENU up). */
export interface Obstacle {
  id: string;
  shape: Shape;
  floor: number;
  ceiling: number;
}

/** An obstacle grown by the buffer: a convex, counter-clockwise polygon that contains shape + buffer disc. */
export interface InflatedObstacle {
  id: string;
  hull: [number, number][];
  floor: number;
  ceiling: number;
}

/** Vertices of a regular polygon circumscribing the circle (c, r): every edge is tangent to the circle. */
export function circumscribe(c: P2, r: number, sides: number, phase = 0): [number, number][] {
  const R = r / Math.cos(Math.PI / sides);
  const out: [number, number][] = [];
  for (let i = 0; i < sides; i++) {
    const a = phase + (2 * Math.PI * (i + 0.5)) / sides;
    out.push([c[0] + R * Math.cos(a), c[1] + R * Math.sin(a)]);
  }
  return out;
}

/**
 * Grows an obstacle by `buffer` metres. Circles become a circumscribed `sides`-gon of radius r + buffer.
 * Polygons are replaced by their convex hull (conservative for concave areas) and grown by the hull of
 * circumscribed polygons around each vertex, which contains the Minkowski sum of the hull and the disc.
 */
export function inflate(obstacle: Obstacle, buffer: number, sides = 24): InflatedObstacle {
  if (!(buffer >= 0)) throw new Error(`inflate: buffer must be a non-negative number, got ${buffer}`);
  if (sides < 6) throw new Error(`inflate: sides must be at least 6, got ${sides}`);
  const { shape } = obstacle;
  let hull: [number, number][];
  if (shape.kind === 'circle') {
    if (!(shape.radius > 0)) throw new Error(`obstacle ${obstacle.id}: radius must be positive`);
    hull = circumscribe(shape.center, shape.radius + buffer, sides);
  } else {
    if (shape.points.length < 3) throw new Error(`obstacle ${obstacle.id}: a polygon needs at least 3 points`);
    const base = convexHull(shape.points);
    if (base.length < 3 || Math.abs(signedArea(base)) < 1e-9) throw new Error(`obstacle ${obstacle.id}: polygon has no area`);
    hull = buffer === 0 ? base : convexHull(base.flatMap((v) => circumscribe(v, buffer, sides)));
  }
  return { id: obstacle.id, hull, floor: obstacle.floor, ceiling: obstacle.ceiling };
}

/** Signed horizontal distance from p to the shape: negative inside, positive outside. */
export function signedDistance(p: P2, shape: Shape): number {
  if (shape.kind === 'circle') return Math.hypot(p[0] - shape.center[0], p[1] - shape.center[1]) - shape.radius;
  const d = distToBoundary(p, shape.points);
  return pointInPolygon(p, shape.points) ? -d : d;
}

/** Whether p (with altitude z) lies inside the obstacle's volume. */
export function insideObstacle(p: P2, z: number, obstacle: Obstacle): boolean {
  return z >= obstacle.floor && z <= obstacle.ceiling && signedDistance(p, obstacle.shape) < 0;
}

/** Axis-aligned bounds of a shape: [minX, minY, maxX, maxY]. */
export function shapeBounds(shape: Shape): [number, number, number, number] {
  if (shape.kind === 'circle') {
    const [x, y] = shape.center;
    return [x - shape.radius, y - shape.radius, x + shape.radius, y + shape.radius];
  }
  let b: [number, number, number, number] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of shape.points) b = [Math.min(b[0], x), Math.min(b[1], y), Math.max(b[2], x), Math.max(b[3], y)];
  return b;
}
