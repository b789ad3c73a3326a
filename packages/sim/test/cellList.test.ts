import { describe, expect, it } from 'vitest';
import { CellList } from '../src/cellList';
import { Rng } from '../src/rng';

/** Every pair (as "lo-hi" of point indices) the forward slices of the cell list yield, with counts. */
function sweptPairs(cells: CellList): Map<string, number> {
  const seen = new Map<string, number>();
  const { order, runStart, eastEnd, northStart, northEnd } = cells;
  const add = (a: number, b: number): void => {
    const key = a < b ? `${a}-${b}` : `${b}-${a}`;
    seen.set(key, (seen.get(key) ?? 0) + 1);
  };
  for (let r = 0; r < cells.runs; r++) {
    for (let s = runStart[r]; s < runStart[r + 1]; s++) {
      for (let t = s + 1; t < eastEnd[r]; t++) add(order[s], order[t]);
      for (let t = northStart[r]; t < northEnd[r]; t++) add(order[s], order[t]);
    }
  }
  return seen;
}

describe('CellList', () => {
  it('meets every pair within one cell size exactly once, and only pairs of adjacent cells', () => {
    const rng = new Rng(31);
    for (const [n, extent] of [[1500, 600], [300, 50], [400, 20_000]] as const) {
      const cell = 50;
      const pos = new Float64Array(3 * n);
      for (let i = 0; i < 3 * n; i++) pos[i] = rng.range(-extent, extent) * (i % 3 === 2 ? 0.05 : 1);
      const cells = new CellList(cell);
      cells.build(pos, n);
      expect(cells.size).toBe(n);
      // order is a permutation, ascending inside each run
      expect(Array.from(cells.order.subarray(0, n)).sort((a, b) => a - b)).toEqual(Array.from({ length: n }, (_, i) => i));
      const seen = sweptPairs(cells);
      for (const times of seen.values()) expect(times).toBe(1);
      let close = 0;
      let adjacent = 0;
      const wrong: string[] = [];
      for (let i = 0; i < n; i++) {
        for (let j = i + 1; j < n; j++) {
          const key = `${i}-${j}`;
          const dx = Math.abs(Math.floor(pos[3 * i] / cell) - Math.floor(pos[3 * j] / cell));
          const dy = Math.abs(Math.floor(pos[3 * i + 1] / cell) - Math.floor(pos[3 * j + 1] / cell));
          const near = dx <= 1 && dy <= 1; // exactly the pairs of same or adjacent cells are met
          if (near) adjacent++;
          if (seen.has(key) !== near) wrong.push(key);
          if (Math.hypot(pos[3 * i] - pos[3 * j], pos[3 * i + 1] - pos[3 * j + 1], pos[3 * i + 2] - pos[3 * j + 2]) < cell) close++;
        }
      }
      expect(wrong).toEqual([]);
      expect(seen.size).toBe(adjacent);
      if (extent === 600) expect(close).toBeGreaterThan(1000);
    }
  });

  it('handles negative coordinates, coincident points, rebuilds with fewer points, and rejects bad ones', () => {
    const cells = new CellList(10);
    const pos = new Float64Array([-0.5, -0.5, 0, 0.5, 0.5, 0, -0.5, -0.5, 0, 25, 0, 0, -9.5, 9.5, 0]);
    cells.build(pos, 5);
    const seen = sweptPairs(cells);
    expect([...seen.keys()].sort()).toEqual(['0-1', '0-2', '0-4', '1-2', '1-4', '2-4']);
    cells.build(pos, 2);
    expect([...sweptPairs(cells).keys()]).toEqual(['0-1']);
    expect(() => cells.build(new Float64Array([NaN, 0, 0]), 1)).toThrow(/point 0 .*not finite/);
    expect(() => cells.build(new Float64Array([1e300, 0, 0]), 1)).toThrow(/beyond/);
    expect(() => new CellList(-1)).toThrow(/cellSize/);
  });
});
