import { describe, expect, it } from 'vitest';
import { NeighbourList, scanChunk } from '../src/neighbourList';
import { Rng } from '../src/rng';

/** How often each pair (lo * count + hi, point indices) is listed. */
function listed(list: NeighbourList, count: number): Uint8Array {
  const seen = new Uint8Array(count * count);
  const { order, start, partner } = list;
  for (let s = 0; s < count; s++) {
    for (let p = start[s]; p < start[s + 1]; p++) {
      const a = order[s];
      const b = order[partner[p]];
      seen[a < b ? a * count + b : b * count + a]++;
    }
  }
  return seen;
}

const dist = (pos: Float64Array, i: number, j: number): number =>
  Math.hypot(pos[3 * i] - pos[3 * j], pos[3 * i + 1] - pos[3 * j + 1], pos[3 * i + 2] - pos[3 * j + 2]);

function scatter(rng: Rng, n: number, extent: number): Float64Array {
  const pos = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    pos[3 * i] = rng.range(-extent, extent);
    pos[3 * i + 1] = rng.range(-extent, extent);
    pos[3 * i + 2] = rng.range(100, 200);
  }
  return pos;
}

describe('NeighbourList', () => {
  it('lists every pair within cutoff + skin exactly once, and none beyond', () => {
    const rng = new Rng(41);
    for (const [n, extent] of [[800, 1200], [300, 60], [500, 30_000]] as const) {
      const pos = scatter(rng, n, extent);
      const list = new NeighbourList(250, 20);
      expect(list.update(pos, n)).toBe(true);
      const seen = listed(list, n);
      let within = 0;
      const wrong: string[] = [];
      for (let i = 0; i < n; i++) {
        for (let j = i + 1; j < n; j++) {
          const near = dist(pos, i, j) < 270;
          if (near) within++;
          if (seen[i * n + j] !== (near ? 1 : 0)) wrong.push(`${i}-${j} listed ${seen[i * n + j]} times`);
        }
      }
      expect(wrong).toEqual([]);
      expect(within).toBeGreaterThan(0);
      expect(list.pairs).toBe(within);
    }
  });

  it('is reused while no pair can have closed in by the skin, however far the group flew, and then holds every pair within the cutoff', () => {
    const rng = new Rng(42);
    const n = 400;
    const pos = scatter(rng, n, 1200);
    const list = new NeighbourList(250, 20);
    list.update(pos, n);
    let reused = 0;
    for (let step = 0; step < 20; step++) {
      // the whole group 3 km further on each time, each point within 4.9 m of its build position
      // plus that drift: 2 x 4.9 m + 1 mm < 20 m, so the list stays valid
      const drift = [3000 * (step + 1), -700 * (step + 1), 5 * step];
      const moved = new Float64Array(pos.length);
      for (let i = 0; i < n; i++) {
        const r = rng.range(0, 4.9);
        const a = rng.range(0, 2 * Math.PI);
        moved[3 * i] = pos[3 * i] + drift[0] + r * Math.cos(a);
        moved[3 * i + 1] = pos[3 * i + 1] + drift[1] + r * Math.sin(a);
        moved[3 * i + 2] = pos[3 * i + 2] + drift[2];
      }
      if (!list.update(moved, n)) reused++;
      const seen = listed(list, n);
      const missing: string[] = [];
      for (let i = 0; i < n; i++) {
        for (let j = i + 1; j < n; j++) if (dist(moved, i, j) < 250 && seen[i * n + j] !== 1) missing.push(`${i}-${j}`);
      }
      expect(missing).toEqual([]);
    }
    expect(reused).toBe(20);
    expect(list.builds).toBe(1);
  });

  it('rebuilds when some pair may have closed in by the skin, or the count changed', () => {
    const rng = new Rng(43);
    const n = 200;
    const pos = scatter(rng, n, 800);
    const list = new NeighbourList(250, 20);
    list.update(pos, n);
    const moved = Float64Array.from(pos);
    // One point 19.9 m on, the rest in place: no pair closed in by 20 m (the drift centre sits
    // half way, 2 x 9.95 m + 1 mm < 20 m): reused. 20.1 m: rebuilt.
    moved[3 * 17] += 19.9;
    expect(list.update(moved, n)).toBe(false);
    moved[3 * 17] += 0.2;
    expect(list.update(moved, n)).toBe(true);
    // Two points 9 m each towards each other... 18 m closer: reused; 10.1 m each: rebuilt.
    moved[3 * 5] += 9;
    moved[3 * 6] -= 9;
    expect(list.update(moved, n)).toBe(false);
    moved[3 * 5] += 1.1;
    moved[3 * 6] -= 1.1;
    expect(list.update(moved, n)).toBe(true);
    expect(list.update(moved, n)).toBe(false);
    expect(list.update(moved, n - 1)).toBe(true);
    expect(list.builds).toBe(4);
    // skin 0: every update rebuilds
    const tight = new NeighbourList(250, 0);
    tight.update(pos, n);
    expect(tight.update(pos, n)).toBe(true);
  });

  it('a build scanned in chunks, in any order, gives the list of a build in one piece', () => {
    const rng = new Rng(44);
    for (const [n, extent] of [[3000, 3000], [40, 50], [700, 40_000]] as const) {
      const pos = scatter(rng, n, extent);
      const whole = new NeighbourList(250, 6.25);
      whole.rebuild(pos, n);
      for (const chunks of [1, 2, 7, 16]) {
        const parts = new NeighbourList(250, 6.25);
        const scan = parts.beginBuild(pos, n, chunks);
        for (let c = chunks - 1; c >= 0; c--) scanChunk(scan, c);
        parts.endBuild();
        expect(parts.builds).toBe(1);
        expect(parts.pairs).toBe(whole.pairs);
        expect(Array.from(parts.order.subarray(0, n))).toEqual(Array.from(whole.order.subarray(0, n)));
        expect(Array.from(parts.start.subarray(0, n + 1))).toEqual(Array.from(whole.start.subarray(0, n + 1)));
        expect(Array.from(parts.partner.subarray(0, whole.pairs))).toEqual(Array.from(whole.partner.subarray(0, whole.pairs)));
      }
    }
    expect(() => new NeighbourList(250, 6.25).beginBuild(new Float64Array(3), 1, 0)).toThrow(/chunks must be a positive integer, got 0/);
  });

  it('names the problem of bad input', () => {
    expect(() => new NeighbourList(0, 10)).toThrow(/cutoff must be a positive finite number, got 0/);
    expect(() => new NeighbourList(250, -1)).toThrow(/skin must be a finite number >= 0, got -1/);
    expect(() => new NeighbourList(250, Number.NaN)).toThrow(/skin must be/);
    const list = new NeighbourList(250, 10);
    const pos = new Float64Array([0, 0, 0, 10, 0, 0]);
    list.update(pos, 2);
    pos[3] = Number.NaN;
    expect(() => list.update(pos, 2)).toThrow(/CellList: point 1 at \(NaN, 0\) is not finite/);
  });
});
