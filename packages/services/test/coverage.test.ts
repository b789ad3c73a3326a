import { describe, expect, it } from 'vitest';
import { signedDistance, type Shape } from '../src/geometry/obstacles';
import { distanceToTracks, planCoverage } from '../src/sar/coverage';
import { CoverageGrid } from '../src/sar/grid';
import { rng } from './rng';

const circle: Shape = { kind: 'circle', center: [120, -40], radius: 250 };
const rotatedRect: Shape = { kind: 'polygon', points: [[0, 0], [600, 200], [530, 410], [-70, 210]] };
const concave: Shape = { kind: 'polygon', points: [[0, 0], [400, 0], [400, 120], [120, 120], [120, 400], [0, 400]] };

/** Seeded sample points inside the shape. */
function pointsIn(shape: Shape, n: number, seed: number): [number, number][] {
  const random = rng(seed);
  const pts: [number, number][] = [];
  const span = 1000;
  while (pts.length < n) {
    const p: [number, number] = [-span + random() * 2 * span, -span + random() * 2 * span];
    if (signedDistance(p, shape) <= 0) pts.push(p);
  }
  return pts;
}

describe('search patterns', () => {
  for (const [name, shape] of [['circle', circle], ['rotated rectangle', rotatedRect], ['concave polygon', concave]] as const) {
    for (const units of [1, 2, 4, 5]) {
      it(`${name}, ${units} unit(s): every point is within swath/2 of a track`, () => {
        const swath = 40;
        const plan = planCoverage(shape, { swath, units });
        expect(plan.tracks).toHaveLength(units);
        expect(plan.pattern).toBe(units === 1 ? 'expanding-square' : 'parallel');
        // No gap between neighbouring tracks wider than the swath.
        expect(plan.spacing).toBeLessThanOrEqual(swath);
        let worst = 0;
        for (const p of pointsIn(shape, 3000, units * 13)) worst = Math.max(worst, distanceToTracks(p, plan.tracks));
        expect(worst).toBeLessThanOrEqual(swath / 2);
        // Work is balanced: the split gives every unit the same track length (within a metre).
        const lengths = plan.lengths;
        expect(Math.max(...lengths) - Math.min(...lengths)).toBeLessThan(1);
      });
    }
  }

  it('parallel tracks on one unit when asked, strips along the long side', () => {
    const plan = planCoverage(rotatedRect, { swath: 50, units: 1, pattern: 'parallel' });
    expect(plan.pattern).toBe('parallel');
    // The long side is about 632 m, the short about 221 m: strips run along the long side, so few of them.
    expect(plan.tracks[0].length / 2).toBeLessThanOrEqual(Math.ceil(221.4 / 40) + 1);
  });

  it('rejects bad parameters with a message naming them', () => {
    expect(() => planCoverage(circle, { swath: 0, units: 2 })).toThrow(/swath/);
    expect(() => planCoverage(circle, { swath: 10, units: 0 })).toThrow(/units/);
  });
});

describe('coverage grid', () => {
  it('counts the fraction searched along a track', () => {
    const grid = new CoverageGrid(circle, 5);
    expect(grid.fraction()).toBe(0);
    const plan = planCoverage(circle, { swath: 40, units: 3 });
    // Walk each track in 2 m steps with the sensor radius: full coverage.
    for (const track of plan.tracks) {
      for (let i = 0; i < track.length - 1; i++) {
        const [a, b] = [track[i], track[i + 1]];
        const n = Math.ceil(Math.hypot(b[0] - a[0], b[1] - a[1]) / 2);
        for (let k = 0; k <= n; k++) grid.mark(a[0] + ((b[0] - a[0]) * k) / n, a[1] + ((b[1] - a[1]) * k) / n, 20);
      }
    }
    expect(grid.fraction()).toBe(1);
    const half = new CoverageGrid(circle, 5);
    half.mark(120, -40, 125);
    expect(half.fraction()).toBeGreaterThan(0.2);
    expect(half.fraction()).toBeLessThan(0.3);
  });
});
