import { describe, expect, it } from 'vitest';
import { ConvoyRole, DEFAULT_CONVOY_GAINS, DEFAULT_CONVOY_PARAMS, SUM_STRIDE, addPair, convoyAcceleration, finishAcceleration } from '../src/convoy';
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

describe('SpatialHash.forwardNeighbours', () => {
  it('lists every pair within one cell size exactly once over all points', () => {
    const rng = new Rng(21);
    const n = 1500;
    const cell = 50;
    const pos = new Float64Array(3 * n);
    for (let i = 0; i < 3 * n; i++) pos[i] = rng.range(-600, 600) * (i % 3 === 2 ? 0.05 : 1);
    const hash = new SpatialHash(cell);
    hash.build(pos, n);
    const out = new Int32Array(n);
    const seen = new Map<string, number>();
    for (let i = 0; i < n; i++) {
      const count = hash.forwardNeighbours(i, out);
      for (let c = 0; c < count; c++) {
        const j = out[c];
        const key = i < j ? `${i}-${j}` : `${j}-${i}`;
        seen.set(key, (seen.get(key) ?? 0) + 1);
      }
    }
    for (const times of seen.values()) expect(times).toBe(1);
    let close = 0;
    for (let i = 0; i < n; i++) {
      for (let j = i + 1; j < n; j++) {
        if (Math.hypot(pos[3 * i] - pos[3 * j], pos[3 * i + 1] - pos[3 * j + 1], pos[3 * i + 2] - pos[3 * j + 2]) < cell) {
          close++;
          expect(seen.has(`${i}-${j}`)).toBe(true);
        }
      }
    }
    expect(close).toBeGreaterThan(1000);
  });

  it('a pair sweep gives the same accelerations as per-agent queries', () => {
    const rng = new Rng(8);
    const n = 400;
    const params = { ...DEFAULT_CONVOY_PARAMS };
    const pos = new Float64Array(3 * n);
    const vel = new Float64Array(3 * n);
    for (let i = 0; i < n; i++) {
      pos[3 * i] = rng.range(0, 2000);
      pos[3 * i + 1] = rng.range(0, 2000);
      pos[3 * i + 2] = rng.range(140, 160);
      for (let d = 0; d < 3; d++) vel[3 * i + d] = rng.range(-5, 5);
    }
    const ref = new Float64Array([0, 0, 150, 10, 0, 0]);
    const hash = new SpatialHash(params.sigma);
    hash.build(pos, n);
    const sweep = new Float64Array(SUM_STRIDE * n);
    const cand = new Int32Array(n);
    for (let i = 0; i < n; i++) {
      const count = hash.forwardNeighbours(i, cand);
      for (let c = 0; c < count; c++) addPair(i, cand[c], pos, vel, params, DEFAULT_CONVOY_GAINS, sweep, true);
    }
    const a = new Float64Array(3 * n);
    const b = new Float64Array(3 * n);
    const scratch = new Float64Array(SUM_STRIDE * n);
    for (let i = 0; i < n; i++) {
      finishAcceleration(i, pos, vel, sweep, params, DEFAULT_CONVOY_GAINS, ConvoyRole.Follower, ref, 500, a, 3 * i);
      const count = hash.query(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], cand);
      convoyAcceleration(i, pos, vel, cand, count, params, DEFAULT_CONVOY_GAINS, ConvoyRole.Follower, ref, 500, scratch, b, 3 * i);
    }
    let worst = 0;
    let largest = 0;
    for (let k = 0; k < 3 * n; k++) {
      worst = Math.max(worst, Math.abs(a[k] - b[k]));
      largest = Math.max(largest, Math.abs(b[k]));
    }
    expect(largest).toBeGreaterThan(0.1);
    expect(worst).toBeLessThan(1e-9);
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
