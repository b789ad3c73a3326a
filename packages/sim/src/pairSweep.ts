import type { ConvoyParams } from '@cam/protocol';
import type { ConvoyGains } from './convoy';
import { SUM_STRIDE } from './convoy';
import { PHI_TABLE, PHI_TABLE_SCALE, phi, phiOfSquared } from './phi';

// The pair terms of the N-convoy model (the terms of `addPair` in convoy.ts: consensus phi * dv, the
// phi-weighted horizontal spacing spring, repulsion with closing speed) for one agent against a
// contiguous range of others, over struct-of-arrays positions and velocities. Each pair is credited
// to both agents (the terms are antisymmetric); i's share is summed in registers and added once.
// Pairs at or beyond sigma cost one squared-distance compare. Within sigma, phi comes from the
// table in phi.ts (error below PHI_TABLE_ERROR) looked up by r^2, so a pair costs one sqrt (the
// horizontal distance of the spacing spring), plus one more inside the repulsion range.

/** Agents in struct-of-arrays form, in the order the sweep reads them (e.g. cell-sorted). */
export interface PairFrame {
  x: Float64Array;
  y: Float64Array;
  z: Float64Array;
  vx: Float64Array;
  vy: Float64Array;
  vz: Float64Array;
  /** Original index of each slot: the tie-break for coincident agents (the lower index goes west). */
  id: Int32Array;
  /** Sums per slot, stride SUM_STRIDE, as `addPair` lays them out. */
  sums: Float64Array;
  /** Scratch: the slots within sigma of the agent being swept (as many entries as agents). */
  hits: Int32Array;
}

/** Constants of the pair terms, derived once per step. */
export interface PairConstants {
  sigma2: number;
  invSigma2: number;
  spacing: number;
  range: number;
  range2: number;
  kRepulsion: number;
  kClosing: number;
  /** Exact phi (exp and sqrt per pair in the middle band) instead of the table: for checks against convoyRhs. */
  exact: boolean;
  sigma: number;
}

export function pairConstants(params: Readonly<ConvoyParams>, gains: Readonly<ConvoyGains>, exact = false): PairConstants {
  const range = gains.repulsionRange * params.minSeparation;
  return {
    exact,
    sigma: params.sigma,
    sigma2: params.sigma * params.sigma,
    invSigma2: 1 / (params.sigma * params.sigma),
    spacing: params.spacing,
    range,
    range2: range * range,
    kRepulsion: gains.kRepulsion,
    kClosing: gains.kClosing,
  };
}

/** Slots of [j0, j1) within sigma of slot i, appended to f.hits from `m` on; returns the new count. */
function within(f: PairFrame, sigma2: number, i: number, j0: number, j1: number, m: number): number {
  const { x, y, z, hits } = f;
  const xi = x[i];
  const yi = y[i];
  const zi = z[i];
  for (let j = j0; j < j1; j++) {
    const dx = x[j] - xi;
    const dy = y[j] - yi;
    const dz = z[j] - zi;
    if (dx * dx + dy * dy + dz * dz < sigma2) hits[m++] = j;
  }
  return m;
}

/**
 * Adds the pair terms of slot i with every slot j in [a0, a1) and [b0, b1) to both agents' sums.
 * A tight first pass keeps the slots within sigma (most are not), so the heavy pass below runs only
 * on real neighbours and the scan loop holds few live values.
 */
export function sweepPairs(f: PairFrame, k: PairConstants, i: number, a0: number, a1: number, b0: number, b1: number): void {
  const { sigma2, invSigma2, spacing, range, range2, kRepulsion, kClosing, exact, sigma } = k;
  let count = within(f, sigma2, i, a0, a1, 0);
  if (b0 < b1) count = within(f, sigma2, i, b0, b1, count);
  if (count === 0) return;
  const { x, y, z, vx, vy, vz, sums, hits } = f;
  const table = PHI_TABLE;
  const scale = PHI_TABLE_SCALE;
  const xi = x[i];
  const yi = y[i];
  const zi = z[i];
  const vxi = vx[i];
  const vyi = vy[i];
  const vzi = vz[i];
  let c0 = 0;
  let c1 = 0;
  let c2 = 0;
  let s0 = 0;
  let s1 = 0;
  let r0 = 0;
  let r1 = 0;
  let r2s = 0;
  for (let h = 0; h < count; h++) {
    const j = hits[h];
    const dx = x[j] - xi;
    const dy = y[j] - yi;
    const dz = z[j] - zi;
    const rh2 = dx * dx + dy * dy;
    const r2 = rh2 + dz * dz;
    // phi by the table in q = r^2 / sigma^2 (within PHI_TABLE_ERROR of the exact one; no sqrt, no exp)
    const q = r2 * invSigma2;
    let w = 1;
    if (q > 0.25) {
      if (exact) w = phi(Math.sqrt(r2), sigma);
      else {
        const t = (q - 0.25) * scale;
        const kt = t | 0;
        w = table[2 * kt] + (t - kt) * table[2 * kt + 1];
      }
    }
    const dvx = vx[j] - vxi;
    const dvy = vy[j] - vyi;
    const dvz = vz[j] - vzi;
    const cx = w * dvx;
    const cy = w * dvy;
    const cz = w * dvz;
    let sx = 0;
    let sy = 0;
    const rh = Math.sqrt(rh2);
    if (rh > 1e-9) {
      const ks = (w * (rh - spacing)) / rh;
      sx = ks * dx;
      sy = ks * dy;
    }
    let rx = 0;
    let ry = 0;
    let rz = 0;
    if (r2 < range2) {
      const r = Math.sqrt(r2);
      if (r > 1e-6) {
        const closing = -(dvx * dx + dvy * dy + dvz * dz) / r;
        const kr = (kRepulsion * (range / r - 1) + (closing > 0 ? kClosing * closing : 0)) / r;
        rx = -kr * dx;
        ry = -kr * dy;
        rz = -kr * dz;
      } else {
        rx = f.id[i] < f.id[j] ? -kRepulsion : kRepulsion;
      }
    }
    c0 += cx;
    c1 += cy;
    c2 += cz;
    s0 += sx;
    s1 += sy;
    r0 += rx;
    r1 += ry;
    r2s += rz;
    const o = SUM_STRIDE * j;
    sums[o] -= cx;
    sums[o + 1] -= cy;
    sums[o + 2] -= cz;
    sums[o + 3] -= sx;
    sums[o + 4] -= sy;
    sums[o + 5] -= rx;
    sums[o + 6] -= ry;
    sums[o + 7] -= rz;
    sums[o + 8] += 1;
  }
  const o = SUM_STRIDE * i;
  sums[o] += c0;
  sums[o + 1] += c1;
  sums[o + 2] += c2;
  sums[o + 3] += s0;
  sums[o + 4] += s1;
  sums[o + 5] += r0;
  sums[o + 6] += r1;
  sums[o + 7] += r2s;
  sums[o + 8] += count;
}

/**
 * Consensus, spacing and count of the link i <- j alone (zeta_ij = 1), added to i's sums, with the
 * same phi as sweepPairs: for graphs other than 'all', whose links are not symmetric.
 */
export function addLink(pos: Float64Array, vel: Float64Array, k: PairConstants, i: number, j: number, sums: Float64Array, o: number): void {
  const dx = pos[3 * j] - pos[3 * i];
  const dy = pos[3 * j + 1] - pos[3 * i + 1];
  const dz = pos[3 * j + 2] - pos[3 * i + 2];
  const rh2 = dx * dx + dy * dy;
  const r2 = rh2 + dz * dz;
  if (r2 >= k.sigma2) return;
  const q = r2 * k.invSigma2;
  const w = q <= 0.25 ? 1 : k.exact ? phi(Math.sqrt(r2), k.sigma) : phiOfSquared(q);
  sums[o] += w * (vel[3 * j] - vel[3 * i]);
  sums[o + 1] += w * (vel[3 * j + 1] - vel[3 * i + 1]);
  sums[o + 2] += w * (vel[3 * j + 2] - vel[3 * i + 2]);
  const rh = Math.sqrt(rh2);
  if (rh > 1e-9) {
    const ks = (w * (rh - k.spacing)) / rh;
    sums[o + 3] += ks * dx;
    sums[o + 4] += ks * dy;
  }
  sums[o + 8] += 1;
}

/**
 * Every pair term of j on i alone, added to i's sums (nothing to j): repulsion always, consensus,
 * spacing and the count when `linked` (zeta_ij = 1). For per-receiver views (the communication
 * model), where i and j see each other in different states and no term is shared. Same maths and
 * phi as sweepPairs.
 */
export function addOneSided(pos: Float64Array, vel: Float64Array, k: PairConstants, i: number, j: number, sums: Float64Array, o: number, linked: boolean): void {
  const dx = pos[3 * j] - pos[3 * i];
  const dy = pos[3 * j + 1] - pos[3 * i + 1];
  const dz = pos[3 * j + 2] - pos[3 * i + 2];
  const rh2 = dx * dx + dy * dy;
  const r2 = rh2 + dz * dz;
  if (r2 >= k.sigma2) return;
  const dvx = vel[3 * j] - vel[3 * i];
  const dvy = vel[3 * j + 1] - vel[3 * i + 1];
  const dvz = vel[3 * j + 2] - vel[3 * i + 2];
  if (r2 < k.range2) {
    const r = Math.sqrt(r2);
    if (r > 1e-6) {
      const closing = -(dvx * dx + dvy * dy + dvz * dz) / r;
      const kr = (k.kRepulsion * (k.range / r - 1) + (closing > 0 ? k.kClosing * closing : 0)) / r;
      sums[o + 5] -= kr * dx;
      sums[o + 6] -= kr * dy;
      sums[o + 7] -= kr * dz;
    } else {
      sums[o + 5] += i < j ? -k.kRepulsion : k.kRepulsion;
    }
  }
  if (!linked) return;
  const q = r2 * k.invSigma2;
  const w = q <= 0.25 ? 1 : k.exact ? phi(Math.sqrt(r2), k.sigma) : phiOfSquared(q);
  sums[o] += w * dvx;
  sums[o + 1] += w * dvy;
  sums[o + 2] += w * dvz;
  const rh = Math.sqrt(rh2);
  if (rh > 1e-9) {
    const ks = (w * (rh - k.spacing)) / rh;
    sums[o + 3] += ks * dx;
    sums[o + 4] += ks * dy;
  }
  sums[o + 8] += 1;
}
