import { describe, expect, it } from 'vitest';
import { convoyInstant } from '../src/convoyFigures';

describe('convoyInstant', () => {
  it('gives the diameter, the closest pair and the polarisation of moving members only', () => {
    const now = convoyInstant([
      { id: 'a', position: [0, 0, 0], velocity: [10, 0, 0] },
      { id: 'b', position: [30, 0, 0], velocity: [0, 10, 0] },
      { id: 'c', position: [30, 40, 0], velocity: [0.1, 0, 0] }, // too slow to have a heading
    ]);
    expect(now.diameter).toBe(50);
    expect(now.closest).toBe(30);
    expect(now.between).toEqual(['a', 'b']);
    expect(now.polarisation).toBeCloseTo(Math.SQRT2 / 2, 12);
  });

  it('has no closest pair with one member, and polarisation 0 when nobody moves', () => {
    const now = convoyInstant([{ id: 'a', position: [1, 2, 3], velocity: [0, 0, 0] }]);
    expect(now).toEqual({ diameter: 0, polarisation: 0, closest: Infinity, between: null });
  });
});
