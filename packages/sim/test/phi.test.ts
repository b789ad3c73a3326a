import { describe, expect, it } from 'vitest';
import { PHI_CLAMPED, PHI_CLAMPED_BIAS, PHI_CLAMPED_LAST, PHI_TABLE_ERROR, PHI_TABLE_INTERVALS, PHI_TABLE_SCALE, phi, phiOfSquared } from '../src/phi';
import { Rng } from '../src/rng';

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

describe('tabulated phi (phiOfSquared)', () => {
  // g(q) = phi(sqrt(q) sigma, sigma); g'' = g (e'' + e'^2) with e = -N / D (see phi.ts).
  const g2 = (q: number): number => {
    const a = Math.sqrt(q) - 0.5;
    const a1 = 1 / (2 * Math.sqrt(q));
    const a2 = -1 / (4 * q * Math.sqrt(q));
    const n0 = a * a;
    const n1 = 2 * a * a1;
    const n2 = 2 * a1 * a1 + 2 * a * a2;
    const d = 1 - q;
    const p = n1 * d + n0;
    const e1 = -p / (d * d);
    const e2 = -(n2 * d * d + 2 * p) / (d * d * d);
    return Math.exp(-n0 / d) * (e2 + e1 * e1);
  };

  it('the analytic second derivative matches finite differences, and its maximum gives the stated bound', () => {
    const g = (q: number): number => phi(Math.sqrt(q), 1);
    for (const q of [0.3, 0.5, 0.8, 0.95, 0.99]) {
      const h = 1e-4;
      expect(g2(q)).toBeCloseTo((g(q + h) - 2 * g(q) + g(q - h)) / (h * h), 2);
    }
    let worst = 0;
    for (let q = 0.25 + 1e-9; q < 1; q += 1e-6) worst = Math.max(worst, Math.abs(g2(q)));
    expect(worst).toBeGreaterThan(60);
    expect(worst).toBeLessThan(67);
    const h = 0.75 / PHI_TABLE_INTERVALS;
    expect((h * h) / 8 * worst).toBeLessThan(PHI_TABLE_ERROR);
  });

  it('stays within PHI_TABLE_ERROR of phi over the whole range, and is exact outside the band', () => {
    const sigma = 250;
    let worst = 0;
    const rng = new Rng(4);
    for (let k = 0; k < 400_000; k++) {
      const s = k < 200_000 ? (k / 200_000) * 1.2 * sigma : rng.range(0.5 * sigma, sigma);
      const err = Math.abs(phiOfSquared((s * s) / (sigma * sigma)) - phi(s, sigma));
      worst = Math.max(worst, err);
    }
    expect(worst).toBeLessThan(PHI_TABLE_ERROR);
    expect(worst).toBeGreaterThan(PHI_TABLE_ERROR / 100); // the bound is not vacuous
    expect(phiOfSquared(0)).toBe(1);
    expect(phiOfSquared(0.25)).toBe(1);
    expect(phiOfSquared(1)).toBe(0);
    expect(phiOfSquared(4)).toBe(0);
    expect(phiOfSquared(1 - 1e-12)).toBeLessThan(1e-12);
  });

  it('PHI_CLAMPED, looked up without a branch for q <= 1/4, is exactly 1 there, the table in the band and 0 at sigma', () => {
    const lookup = (q: number): number => {
      const t = q * PHI_TABLE_SCALE + PHI_CLAMPED_BIAS;
      let k = t | 0;
      k &= ~(k >> 31);
      k = Math.min(k, PHI_CLAMPED_LAST);
      return PHI_CLAMPED[2 * k] + (t - k) * PHI_CLAMPED[2 * k + 1];
    };
    let below = 0;
    for (let q = 0; q <= 0.25; q += 1e-4) if (lookup(q) !== 1) below++;
    expect(below).toBe(0);
    expect(lookup(0.25)).toBe(1);
    expect(lookup(1)).toBe(0);
    // beyond sigma (a listed pair of the neighbour list may be up to sigma + 2 skin apart): exactly 0
    let beyond = 0;
    for (let q = 1; q <= 100; q += 1e-3) if (lookup(q) !== 0) beyond++;
    expect(beyond).toBe(0);
    expect(lookup(1e5)).toBe(0);
    let worst = 0;
    let worstExact = 0;
    const rng = new Rng(5);
    for (let k = 0; k < 100_000; k++) {
      const q = rng.range(0.25, 1);
      worst = Math.max(worst, Math.abs(lookup(q) - phiOfSquared(q)));
      worstExact = Math.max(worstExact, Math.abs(lookup(q) - phi(Math.sqrt(q), 1)));
    }
    expect(worstExact).toBeLessThan(PHI_TABLE_ERROR);
    // the same nodes as PHI_TABLE; t differs from phiOfSquared's only by rounding
    expect(worst).toBeLessThan(1e-12);
  });
});
