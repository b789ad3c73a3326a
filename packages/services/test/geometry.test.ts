import { describe, expect, it } from 'vitest';
import type { Vec3 } from '@cam/protocol';
import { signedDistance, type Obstacle } from '../src/geometry/obstacles';
import { reroute, inflateZones } from '../src/geometry/reroute';
import { routeLength, sample } from '../src/geometry/route';
import { buildVisibilityGraph, shortestPath } from '../src/geometry/visibility';
import { rng } from './rng';

const straight: Vec3[] = [[-2000, 0, 300], [2000, 0, 300]];
const circle = (id: string, x: number, y: number, r: number): Obstacle => ({ id, shape: { kind: 'circle', center: [x, y], radius: r }, floor: 0, ceiling: 1000 });
const polygon = (id: string, pts: [number, number][]): Obstacle => ({ id, shape: { kind: 'polygon', points: pts }, floor: 0, ceiling: 1000 });

/** Smallest clearance between the densely sampled route and any zone, metres. */
function clearance(route: Vec3[], zones: Obstacle[]): number {
  let min = Infinity;
  for (const p of sample(route, 0.5)) for (const z of zones) if (p[2] >= z.floor && p[2] <= z.ceiling) min = Math.min(min, signedDistance([p[0], p[1]], z.shape));
  return min;
}

describe('reroute around no-fly zones', () => {
  it('goes around a circle on the route, never entering the inflated zone', () => {
    const zone = circle('sar-1', 0, 0, 250);
    const out = reroute(straight, [zone], { buffer: 100 });
    expect(out.changed).toBe(true);
    expect(out.avoiding).toEqual(['sar-1']);
    expect(clearance(out.route, [zone])).toBeGreaterThanOrEqual(100 - 1e-6);
    expect(out.route[0]).toEqual(straight[0]);
    expect(out.route[out.route.length - 1]).toEqual(straight[1]);
    // Around a 350 m circle the shortest detour is at most half its (polygonal) circumference longer than the chord.
    const extra = routeLength(out.route) - 4000;
    expect(extra).toBeGreaterThan(0);
    expect(extra).toBeLessThan(Math.PI * 350 - 700 + 50);
  });

  it('picks the shorter side of an off-centre circle', () => {
    const zone = circle('z', 0, 120, 250);
    const out = reroute(straight, [zone], { buffer: 80 });
    expect(clearance(out.route, [zone])).toBeGreaterThanOrEqual(80 - 1e-6);
    // The zone sits north of the route, so the detour passes south of it.
    const ys = out.route.map((p) => p[1]);
    expect(Math.min(...ys)).toBeLessThan(-100);
    expect(Math.max(...ys)).toBeLessThanOrEqual(1e-9);
  });

  it('goes around convex and concave polygons', () => {
    const square = polygon('sq', [[-200, -150], [150, -250], [250, 180], [-120, 220]]);
    const ell = polygon('ell', [[-300, -300], [300, -300], [300, -100], [-100, -100], [-100, 300], [-300, 300]]);
    for (const zone of [square, ell]) {
      const out = reroute(straight, [zone], { buffer: 60 });
      expect(out.changed).toBe(true);
      expect(clearance(out.route, [zone])).toBeGreaterThanOrEqual(60 - 1e-6);
    }
  });

  it('leaves the route unchanged when no zone is on it', () => {
    const off = reroute(straight, [circle('far', 0, 900, 250)], { buffer: 100 });
    expect(off.changed).toBe(false);
    expect(off.route).toEqual(straight);
    // Below the route's altitude band (zone ceiling 150 m, route at 300 m, buffer 100 m): no change either.
    const low: Obstacle = { ...circle('low', 0, 0, 250), ceiling: 150 };
    expect(reroute(straight, [low], { buffer: 100 }).changed).toBe(false);
    // A zone behind the convoy's progress does not matter.
    expect(reroute(straight, [circle('behind', -1500, 0, 100)], { buffer: 50, fromS: 2500 }).changed).toBe(false);
  });

  it('handles several overlapping and separate zones on a bent route, seeded', () => {
    const route: Vec3[] = [[-3000, -500, 300], [-1000, 400, 300], [1200, -300, 320], [3000, 600, 300]];
    const random = rng(7);
    for (let trial = 0; trial < 30; trial++) {
      const zones: Obstacle[] = [];
      for (let k = 0; k < 3; k++) {
        const x = -2500 + random() * 5000;
        const y = -400 + random() * 800;
        if (random() < 0.5) zones.push(circle(`c${k}`, x, y, 80 + random() * 250));
        else {
          const r = 100 + random() * 200;
          const pts: [number, number][] = [];
          for (let v = 0; v < 5; v++) {
            const a = (v / 5) * 2 * Math.PI + random() * 0.8;
            pts.push([x + r * Math.cos(a) * (0.5 + random()), y + r * Math.sin(a) * (0.5 + random())]);
          }
          zones.push(polygon(`p${k}`, pts));
        }
      }
      const out = reroute(route, zones, { buffer: 50 });
      if (out.endBlocked) continue;
      expect(clearance(out.route, zones), `trial ${trial}`).toBeGreaterThanOrEqual(50 - 1e-6);
      expect(out.route[out.route.length - 1]).toEqual(route[route.length - 1]);
    }
  });

  it('starts from the convoy progress point', () => {
    const out = reroute(straight, [circle('z', 500, 0, 200)], { buffer: 50, fromS: 1000 });
    expect(out.route[0]).toEqual([-1000, 0, 300]);
    expect(out.changed).toBe(true);
  });
});

describe('visibility graph shortest path', () => {
  /** Every simple path from node 0 to node 1, by depth-first search: the candidate set. */
  function bruteForce(adjacency: [number, number][][]): number {
    let best = Infinity;
    const seen = new Uint8Array(adjacency.length);
    const walk = (u: number, len: number) => {
      if (len >= best) return;
      if (u === 1) {
        best = len;
        return;
      }
      seen[u] = 1;
      for (const [v, w] of adjacency[u]) if (!seen[v]) walk(v, len + w);
      seen[u] = 0;
    };
    walk(0, 0);
    return best;
  }

  it('is the shortest over all candidate paths (brute force), seeded', () => {
    const random = rng(42);
    for (let trial = 0; trial < 12; trial++) {
      const zones: Obstacle[] = [];
      for (let k = 0; k < 2; k++) zones.push(circle(`c${k}`, -400 + random() * 800, -200 + random() * 400, 100 + random() * 150));
      zones.push(polygon('p', [[-100 + random() * 50, 300], [100, 320 + random() * 50], [50, 500]]));
      const hulls = inflateZones(zones, 30, 8).map((z) => z.hull);
      const graph = buildVisibilityGraph([-1000, random() * 100], [1000, random() * 100 - 50], hulls);
      const found = shortestPath(graph);
      expect(found).not.toBeNull();
      expect(found!.length).toBeCloseTo(bruteForce(graph.adjacency), 9);
    }
  });
});
