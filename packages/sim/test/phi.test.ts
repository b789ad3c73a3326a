import { describe, expect, it } from 'vitest';
import { phi } from '../src/phi';

describe('phi (compact-support interaction function)', () => {
  const sigma = 250;

  it('is 1 at 0 and up to sigma/2, 0 at sigma and beyond', () => {
    expect(phi(0, sigma)).toBe(1);
    expect(phi(sigma / 4, sigma)).toBe(1);
    expect(phi(sigma / 2, sigma)).toBe(1);
    expect(phi(sigma, sigma)).toBe(0);
    expect(phi(1.5 * sigma, sigma)).toBe(0);
    expect(phi(1e9, sigma)).toBe(0);
    const mid = phi(0.75 * sigma, sigma);
    expect(mid).toBeGreaterThan(0);
    expect(mid).toBeLessThan(1);
  });

  it('is non-increasing', () => {
    let prev = phi(0, sigma);
    for (let s = 0; s <= 1.2 * sigma; s += sigma / 5000) {
      const v = phi(s, sigma);
      expect(v).toBeLessThanOrEqual(prev);
      expect(v).toBeGreaterThanOrEqual(0);
      prev = v;
    }
  });

  // One-sided difference quotients on both sides of a point must agree as h shrinks (C1).
  const slopeLeft = (s: number, h: number): number => (phi(s, sigma) - phi(s - h, sigma)) / h;
  const slopeRight = (s: number, h: number): number => (phi(s + h, sigma) - phi(s, sigma)) / h;

  it('is continuous with continuous slope at sigma/2', () => {
    const s = sigma / 2;
    for (const h of [1e-2, 1e-3, 1e-4]) {
      expect(Math.abs(phi(s + h, sigma) - phi(s - h, sigma))).toBeLessThan(10 * h * h);
      expect(slopeLeft(s, h)).toBe(0);
      // Right slope ~ -2h / (sigma^2 - s^2): goes to 0 linearly with h.
      expect(Math.abs(slopeRight(s, h))).toBeLessThan((4 * h) / (sigma * sigma - s * s) + 1e-12);
    }
    expect(Math.abs(slopeRight(s, 1e-4))).toBeLessThan(Math.abs(slopeRight(s, 1e-2)) / 50);
  });

  it('is continuous with continuous slope at sigma', () => {
    const s = sigma;
    let prevValue = Infinity;
    let prevSlope = Infinity;
    for (const f of [0.02, 0.01, 0.005, 0.0025]) {
      const h = sigma * f;
      const value = phi(s - h, sigma);
      const slope = Math.abs(slopeLeft(s, h));
      expect(slopeRight(s, h)).toBe(0);
      // Value and slope from the left vanish faster than any power of h.
      expect(value).toBeLessThan(prevValue / 10);
      expect(slope).toBeLessThan(prevSlope / 10);
      prevValue = value;
      prevSlope = slope;
    }
    expect(prevValue).toBeLessThan(1e-20);
    expect(prevSlope).toBeLessThan(1e-20);
  });

  it('scales with sigma', () => {
    expect(phi(0.7 * 100, 100)).toBeCloseTo(phi(0.7 * 400, 400), 12);
  });
});
