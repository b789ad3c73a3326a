import { describe, expect, it } from 'vitest';
import { type ConflictParams, type ConflictState, ConflictDetector, detectConflictsAllPairs, detectStates } from '../src/conflicts';
import { Rng } from '../src/rng';

// Hand-worked geometries (rpz 50 m, hpz 15 m, lookahead 60 s unless said), then the cell-list
// detector against the all-pairs one on seeded random traffic, and its cost as N grows.

const P: ConflictParams = { rpz: 50, hpz: 15, lookahead: 60 };
type V3 = [number, number, number];
const st = (id: string, position: V3, velocity: V3): ConflictState => ({ id, position, velocity });

describe('state-based conflict detection: hand-worked geometries', () => {
  it('head-on: closest approach at 50 s, zero miss distance, window 50 -+ 2.5 s', () => {
    const r = detectStates([st('a', [0, 0, 100], [10, 0, 0]), st('b', [1000, 0, 100], [-10, 0, 0])], P);
    expect(r.losses).toEqual([]);
    expect(r.conflicts).toHaveLength(1);
    const c = r.conflicts[0];
    expect([c.a, c.b]).toEqual(['a', 'b']);
    expect(c.tcpa).toBeCloseTo(50, 9);
    expect(c.dcpa).toBeCloseTo(0, 9);
    expect(c.tin).toBeCloseTo(47.5, 9);
    expect(c.tout).toBeCloseTo(52.5, 9);
    // beyond the lookahead: nothing
    expect(detectStates([st('a', [0, 0, 100], [10, 0, 0]), st('b', [1000, 0, 100], [-10, 0, 0])], { ...P, lookahead: 40 }).conflicts).toEqual([]);
    // 30 m apart vertically, level: the vertical intervals never meet
    expect(detectStates([st('a', [0, 0, 100], [10, 0, 0]), st('b', [1000, 0, 130], [-10, 0, 0])], P).conflicts).toEqual([]);
  });

  it('crossing at 90 degrees, with and without a miss distance', () => {
    const hit = detectStates([st('a', [-500, 0, 100], [10, 0, 0]), st('b', [0, -500, 100], [0, 10, 0])], P).conflicts[0];
    expect(hit.tcpa).toBeCloseTo(50, 9);
    expect(hit.dcpa).toBeCloseTo(0, 9);
    expect(hit.tin).toBeCloseTo(50 - Math.sqrt(2500 / 200), 9);
    // b 40 m further north: r = (500, -460), v = (-10, 10): tcpa 48 s, CPA at (20, 20)
    const miss = detectStates([st('a', [-500, 0, 100], [10, 0, 0]), st('b', [0, -460, 100], [0, 10, 0])], P).conflicts[0];
    expect(miss.tcpa).toBeCloseTo(48, 9);
    expect(miss.dcpa).toBeCloseTo(Math.sqrt(800), 9);
    expect(miss.tin).toBeCloseTo(48 - Math.sqrt(8.5), 9);
    expect(miss.tout).toBeCloseTo(48 + Math.sqrt(8.5), 9);
    // b 100 m further north: misses by 70.7 m, no conflict
    expect(detectStates([st('a', [-500, 0, 100], [10, 0, 0]), st('b', [0, -400, 100], [0, 10, 0])], P).conflicts).toEqual([]);
  });

  it('overtaking: the faster one behind, 20 m to the side, closes at 5 m/s', () => {
    const c = detectStates([st('slow', [0, 0, 100], [10, 0, 0]), st('fast', [-200, 20, 100], [15, 0, 0])], P).conflicts[0];
    expect([c.a, c.b]).toEqual(['fast', 'slow']);
    expect(c.tcpa).toBeCloseTo(40, 9);
    expect(c.dcpa).toBeCloseTo(20, 9);
    expect(c.tin).toBeCloseTo(40 - Math.sqrt(84), 9);
    expect(c.tout).toBeCloseTo(40 + Math.sqrt(84), 9);
  });

  it('vertical only: one climbs at 2 m/s towards one hovering 100 m above', () => {
    const r = detectStates([st('a', [0, 0, 100], [0, 0, 2]), st('b', [0, 0, 200], [0, 0, 0])], P);
    expect(r.losses).toEqual([]);
    const c = r.conflicts[0];
    expect(c.tcpa).toBe(0);
    expect(c.dcpa).toBe(0);
    expect(c.tin).toBeCloseTo(42.5, 9);
    expect(c.tout).toBeCloseTo(57.5, 9);
    // descending away: no conflict
    expect(detectStates([st('a', [0, 0, 100], [0, 0, -2]), st('b', [0, 0, 200], [0, 0, 0])], P).conflicts).toEqual([]);
  });

  it('diverging: no conflict when apart; inside the zone it is a loss and a conflict until it exits', () => {
    expect(detectStates([st('a', [0, 0, 100], [-10, 0, 0]), st('b', [200, 0, 100], [10, 0, 0])], P).conflicts).toEqual([]);
    const r = detectStates([st('a', [0, 0, 100], [-10, 0, 0]), st('b', [30, 0, 105], [10, 0, 0])], P);
    expect(r.losses).toEqual([{ a: 'a', b: 'b', distance: 30 }]);
    const c = r.conflicts[0];
    expect(c.tcpa).toBeCloseTo(-1.5, 9);
    expect(c.tin).toBeCloseTo(-4, 9);
    expect(c.tout).toBeCloseTo(1, 9);
  });

  it('parallel at the limit: exactly rpz apart is clear, just inside is a loss for ever', () => {
    expect(detectStates([st('a', [0, 0, 100], [10, 0, 0]), st('b', [0, 50, 100], [10, 0, 0])], P)).toEqual({ conflicts: [], losses: [] });
    // different speeds on tracks rpz apart: closest approach is exactly rpz, not inside
    expect(detectStates([st('a', [0, 0, 100], [10, 0, 0]), st('b', [-100, 50, 100], [15, 0, 0])], P).conflicts).toEqual([]);
    const r = detectStates([st('a', [0, 0, 100], [10, 0, 0]), st('b', [0, 49.9, 100], [10, 0, 0])], P);
    expect(r.losses).toHaveLength(1);
    expect(r.conflicts[0]).toMatchObject({ tcpa: 0, tin: -Infinity, tout: Infinity });
    expect(r.conflicts[0].dcpa).toBeCloseTo(49.9, 9);
  });

  it('names each unordered pair once with a < b, whatever the input order', () => {
    const states = [st('z', [0, 0, 100], [10, 0, 0]), st('m', [1000, 0, 100], [-10, 0, 0]), st('c', [500, -500, 100], [0, 10, 0])];
    const r = detectStates(states, P);
    expect(r.conflicts.map((c) => `${c.a}-${c.b}`)).toEqual(['c-m', 'c-z', 'm-z']);
    expect(detectStates([...states].reverse(), P)).toEqual(r);
  });

  it('rejects bad parameters and duplicate ids, naming them', () => {
    expect(() => new ConflictDetector({ ...P, rpz: 0 })).toThrow(/rpz must be a positive finite number, got 0/);
    expect(() => new ConflictDetector({ ...P, lookahead: Number.NaN })).toThrow(/lookahead/);
    expect(() => detectStates([st('a', [0, 0, 0], [0, 0, 0]), st('a', [1, 0, 0], [0, 0, 0])], P)).toThrow(/duplicate id 'a'/);
  });
});

/** Seeded traffic at a constant density: n agents over a square of side sqrt(n) * spacing. */
function traffic(n: number, seed: number, spacing = 60): { pos: Float64Array; vel: Float64Array } {
  const rng = new Rng(seed);
  const side = Math.sqrt(n) * spacing;
  const pos = new Float64Array(3 * n);
  const vel = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    pos[3 * i] = rng.range(-side / 2, side / 2);
    pos[3 * i + 1] = rng.range(-side / 2, side / 2);
    pos[3 * i + 2] = rng.range(60, 180);
    const heading = rng.range(0, 2 * Math.PI);
    const speed = rng.range(0, 16);
    vel[3 * i] = speed * Math.cos(heading);
    vel[3 * i + 1] = speed * Math.sin(heading);
    vel[3 * i + 2] = rng.next() < 0.2 ? rng.range(-3, 5) : 0;
  }
  return { pos, vel };
}

describe('cell-list detection against all pairs', () => {
  it('finds exactly the same conflicts and losses on seeded random traffic', () => {
    const detector = new ConflictDetector({ rpz: 50, hpz: 15, lookahead: 20 });
    for (const [n, seed] of [[400, 1], [1500, 2], [3000, 3]] as const) {
      const { pos, vel } = traffic(n, seed);
      const fast = detector.detect(pos, vel, n);
      const ref = detectConflictsAllPairs(pos, vel, n, detector.params);
      expect(fast.conflicts.length).toBeGreaterThan(10);
      expect(fast.losses.length).toBeGreaterThan(0);
      expect(fast.conflicts).toEqual(ref.conflicts);
      expect(fast.losses).toEqual(ref.losses);
      expect(fast.candidates).toBeLessThan(ref.candidates);
    }
  });

  it('costs the same per agent at 500 and 8000 agents (linear in N) while all pairs grow with N', () => {
    const detector = new ConflictDetector({ rpz: 50, hpz: 15, lookahead: 20 });
    const perAgent = (n: number): number => {
      const { pos, vel } = traffic(n, n, 150);
      return detector.detect(pos, vel, n).candidates / n;
    };
    const small = perAgent(500);
    const large = perAgent(8000);
    // all pairs: (n - 1) / 2 per agent, 16x more at 8000 than at 500
    expect(large / small).toBeLessThan(1.5);
    expect(large).toBeLessThan(7999 / 2 / 10);
  });
});
