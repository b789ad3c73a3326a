import { describe, expect, it } from 'vitest';
import { DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { ConvoySwarm } from '../src/convoySwarm';
import { Rng } from '../src/rng';
import { SpatialHash } from '../src/spatialHash';

describe('SpatialHash', () => {
  it('lists every point within one cell size, each once, and only points from nearby cell columns', () => {
    const rng = new Rng(11);
    for (const [n, extent] of [[50, 300], [2000, 5000], [3000, 200]] as const) {
      const cell = 100;
      const pos = new Float64Array(3 * n);
      for (let i = 0; i < 3 * n; i++) pos[i] = rng.range(-extent, extent);
      const hash = new SpatialHash(cell);
      hash.build(pos, n);
      expect(hash.size).toBe(n);
      const out = new Int32Array(n);
      let extra = 0;
      let queries = 0;
      for (let q = 0; q < 200; q++) {
        const i = rng.int(n);
        const x = pos[3 * i];
        const y = pos[3 * i + 1];
        const z = pos[3 * i + 2];
        const count = hash.query(x, y, z, out);
        const found = new Set(Array.from(out.subarray(0, count)));
        expect(found.size).toBe(count); // no duplicates
        expect(found.has(i)).toBe(true);
        for (let j = 0; j < n; j++) {
          const d = Math.hypot(pos[3 * j] - x, pos[3 * j + 1] - y, pos[3 * j + 2] - z);
          if (d < cell) expect(found.has(j)).toBe(true);
        }
        // Buckets are shared by distant cells only by hash collision: the list stays short.
        let inBox = 0;
        for (const j of found) {
          const far = Math.max(Math.abs(pos[3 * j] - x), Math.abs(pos[3 * j + 1] - y)); // cells are columns
          if (far < 2 * cell) inBox++;
        }
        extra += count - inBox;
        queries++;
      }
      // Expected strays: 9 buckets read, n / buckets points each.
      expect(extra / queries).toBeLessThan((2 * 9 * n) / hash.buckets + 1);
    }
  });

  it('handles negative coordinates, coincident points and rebuilds with other sizes', () => {
    const hash = new SpatialHash(10);
    const pos = new Float64Array([-0.5, -0.5, 0, 0.5, 0.5, 0, -0.5, -0.5, 0, 25, 0, 0]);
    hash.build(pos, 4);
    const out = new Int32Array(4);
    const within = (count: number): number[] =>
      Array.from(out.subarray(0, count)).filter((j) => Math.hypot(pos[3 * j], pos[3 * j + 1], pos[3 * j + 2]) < 10).sort();
    expect(within(hash.query(0, 0, 0, out))).toEqual([0, 1, 2]);
    hash.build(pos, 2);
    expect(within(hash.query(0, 0, 0, out))).toEqual([0, 1]);
    expect(() => new SpatialHash(0)).toThrow(/cellSize/);
  });
});

describe('ConvoySwarm: spatial hash and all-pairs give the same convoy', () => {
  it('matches the naive step to rounding for 300 agents over 200 steps', () => {
    const make = (): ConvoySwarm => {
      const s = new ConvoySwarm({ n: 300, params: { ...DEFAULT_CONVOY_PARAMS }, route: [[0, 0, 150], [20_000, 0, 150]], speed: 40, maxAccel: 3, maxSpeed: 60 });
      const rng = new Rng(5);
      for (let i = 0; i < 300; i++) {
        s.pos[3 * i] = (i % 20) * 80 + rng.range(-10, 10);
        s.pos[3 * i + 1] = Math.floor(i / 20) * 80 + rng.range(-10, 10);
        s.pos[3 * i + 2] = 150 + rng.range(-5, 5);
        s.vel[3 * i] = rng.range(-3, 3);
      }
      return s;
    };
    const a = make();
    const b = make();
    for (let t = 0; t < 200; t++) {
      a.step(0.02, false);
      b.step(0.02, true);
    }
    let worst = 0;
    for (let k = 0; k < a.pos.length; k++) worst = Math.max(worst, Math.abs(a.pos[k] - b.pos[k]), Math.abs(a.vel[k] - b.vel[k]));
    expect(worst).toBeLessThan(1e-9);
    // And something did happen: the agents moved.
    expect(Math.abs(a.pos[0] - make().pos[0])).toBeGreaterThan(1);
  });
});
