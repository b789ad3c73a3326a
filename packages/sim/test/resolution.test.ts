import { describe, expect, it } from 'vitest';
import { ConflictDetector } from '../src/conflicts';
import { DEFAULT_MVP, type MvpParams, addMvpDelta, clampVelocity } from '../src/resolution';
import { Rng } from '../src/rng';

// MVP on straight-line motion: after both vehicles of a pair add their velocity change, the
// detector finds no conflict any more (the CPA moved out past rpz), for hand-made and random pairs.

const DET = { rpz: 30, hpz: 10, lookahead: 60 };

/** Both agents resolve (each its own view), returns the new velocities. */
function resolvePair(p: MvpParams, pos: number[], vel: number[]): Float64Array {
  const detector = new ConflictDetector(DET);
  const c = detector.detect(Float64Array.from(pos), Float64Array.from(vel), 2).conflicts[0];
  expect(c).toBeDefined();
  const out = Float64Array.from(vel);
  const da = new Float64Array(3);
  const db = new Float64Array(3);
  const r = [pos[3] - pos[0], pos[4] - pos[1], pos[5] - pos[2]];
  const v = [vel[3] - vel[0], vel[4] - vel[1], vel[5] - vel[2]];
  addMvpDelta(p, r[0], r[1], r[2], v[0], v[1], v[2], c.tcpa, c.tin, true, da);
  addMvpDelta(p, -r[0], -r[1], -r[2], -v[0], -v[1], -v[2], c.tcpa, c.tin, false, db);
  for (let k = 0; k < 3; k++) {
    out[k] += da[k];
    out[3 + k] += db[k];
  }
  return out;
}

const conflictsAfter = (pos: number[], vel: Float64Array): number =>
  new ConflictDetector(DET).detect(Float64Array.from(pos), vel, 2).conflicts.length;

describe('MVP resolution', () => {
  it('head-on: both turn right and pass at least rpz apart', () => {
    const pos = [0, 0, 100, 1000, 0, 100];
    const vel = resolvePair(DEFAULT_MVP, pos, [10, 0, 0, -10, 0, 0]);
    expect(vel[1]).toBeLessThan(0); // eastbound turns south (right)
    expect(vel[4]).toBeGreaterThan(0); // westbound turns north (right)
    expect(conflictsAfter(pos, vel)).toBe(0);
  });

  it('crossing at 90 degrees: resolved horizontally, and vertically when asked, without horizontal change', () => {
    const pos = [-500, 0, 100, 0, -480, 100];
    const vel0 = [10, 0, 0, 0, 10, 0];
    expect(conflictsAfter(pos, resolvePair(DEFAULT_MVP, pos, vel0))).toBe(0);
    const vertical = resolvePair({ ...DEFAULT_MVP, mode: 'vertical' }, pos, vel0);
    expect([vertical[0], vertical[1], vertical[3], vertical[4]]).toEqual([10, 0, 0, 10]);
    expect(vertical[2] * vertical[5]).toBeLessThan(0); // one climbs, one descends
    expect(conflictsAfter(pos, vertical)).toBe(0);
  });

  it('resolves seeded random conflicting pairs in every mode', () => {
    const rng = new Rng(17);
    let tried = 0;
    for (let k = 0; tried < 200 && k < 10_000; k++) {
      const heading = rng.range(0, 2 * Math.PI);
      const pos = [0, 0, 100, rng.range(-600, 600), rng.range(-600, 600), 100 + rng.range(-8, 8)];
      const vel = [12 * Math.cos(heading), 12 * Math.sin(heading), 0, rng.range(-12, 12), rng.range(-12, 12), 0];
      const c = new ConflictDetector(DET).detect(Float64Array.from(pos), Float64Array.from(vel), 2).conflicts[0];
      if (!c || c.tin < 5) continue; // resolution needs a little time; losses now are not this test's
      tried++;
      for (const mode of ['horizontal', 'vertical', 'both'] as const) {
        expect(conflictsAfter(pos, resolvePair({ ...DEFAULT_MVP, mode }, pos, vel)), `${mode} ${pos} ${vel}`).toBe(0);
      }
    }
    expect(tried).toBe(200);
  });

  it('clampVelocity keeps the heading and bounds speed and climb', () => {
    const v = [30, 40, 9];
    clampVelocity(v, 10, 5, 3);
    expect(v[0]).toBeCloseTo(6, 12);
    expect(v[1]).toBeCloseTo(8, 12);
    expect(v[2]).toBe(5);
  });
});
