import { SUM_STRIDE } from './convoy';
import type { PairConstants } from './pairSweep';
import { PHI_CLAMPED, PHI_CLAMPED_BIAS, PHI_TABLE_SCALE, phi } from './phi';

// The pair terms of the N-convoy model over a neighbour list (neighbourList.ts): the same terms as
// sweepPairs (consensus phi * dv, the phi-weighted horizontal spacing spring, repulsion with closing
// speed), each pair evaluated once and credited to both agents.
//
// The agents sit in records of RECORD numbers, one per sorted slot: state and sums side by side,
// so a partner costs two adjacent cache lines (state, then the sums it is credited with) where
// separate arrays cost eight. For each slot a first pass keeps the partners within sigma (one
// squared distance each, branch-free: whether a listed partner is within sigma follows no pattern
// a branch predictor could learn); the second pass evaluates the terms on those alone. phi comes
// from PHI_CLAMPED by r^2 (no branch for r <= sigma/2; within PHI_TABLE_ERROR of the exact phi).

/** Numbers per slot record: x y z vx vy vz, n_i, index | consensus xyz, spacing xy, repulsion xyz. */
export const RECORD = 16;
const N = 6;
const ID = 7;
const SUMS = 8;

/** Copies agents into records in `order` (slot s holds agent order[s]) and clears the sums. */
export function gatherRecords(pos: Float64Array, vel: Float64Array, order: Int32Array, n: number, rec: Float64Array): void {
  for (let s = 0; s < n; s++) {
    const i = order[s];
    const o = RECORD * s;
    const a = 3 * i;
    rec[o] = pos[a];
    rec[o + 1] = pos[a + 1];
    rec[o + 2] = pos[a + 2];
    rec[o + 3] = vel[a];
    rec[o + 4] = vel[a + 1];
    rec[o + 5] = vel[a + 2];
    rec[o + N] = 0;
    rec[o + ID] = i;
    for (let m = SUMS; m < RECORD; m++) rec[o + m] = 0;
  }
}

/** The records' sums back to agent order, in addPair's layout (stride SUM_STRIDE, n_i last). */
export function scatterSums(rec: Float64Array, order: Int32Array, n: number, sums: Float64Array): void {
  for (let s = 0; s < n; s++) {
    const o = RECORD * s;
    const q = SUM_STRIDE * order[s];
    for (let m = 0; m < 8; m++) sums[q + m] = rec[o + SUMS + m];
    sums[q + 8] = rec[o + N];
  }
}

/** Record offsets (RECORD * slot) of a neighbour list's partners, into `out` (grown when short); returns it. */
export function partnerOffsets(partner: Int32Array, count: number, out: Int32Array): Int32Array {
  const offsets = out.length >= count ? out : new Int32Array(count + (count >> 2));
  for (let p = 0; p < count; p++) offsets[p] = RECORD * partner[p];
  return offsets;
}

/**
 * sweepSlot for every slot (a loop of its own: see ConvoySwarm.step). `offsets`: the list's partners
 * as record offsets (partnerOffsets: no multiply per pair), `hits`: scratch of n entries.
 */
export function sweepList(rec: Float64Array, k: PairConstants, offsets: Int32Array, start: Int32Array, n: number, hits: Int32Array): void {
  for (let s = 0; s < n; s++) sweepSlot(rec, k, s, offsets, start[s], start[s + 1], hits);
}

/** The pair terms of slot i with its listed partners (record offsets offsets[p0 .. p1)) that lie within sigma. */
function sweepSlot(rec: Float64Array, k: PairConstants, i: number, offsets: Int32Array, p0: number, p1: number, hits: Int32Array): void {
  const oi = RECORD * i;
  const xi = rec[oi];
  const yi = rec[oi + 1];
  const zi = rec[oi + 2];
  const sigma2 = k.sigma2;
  let m = 0;
  for (let p = p0; p < p1; p++) {
    const o = offsets[p];
    const dx = rec[o] - xi;
    const dy = rec[o + 1] - yi;
    const dz = rec[o + 2] - zi;
    hits[m] = o;
    m += +(dx * dx + dy * dy + dz * dz < sigma2);
  }
  if (m === 0) return;
  const { spacing, range, range2, kRepulsion, kClosing, exact, sigma } = k;
  const tScale = k.invSigma2 * PHI_TABLE_SCALE;
  const table = PHI_CLAMPED;
  const vxi = rec[oi + 3];
  const vyi = rec[oi + 4];
  const vzi = rec[oi + 5];
  let c0 = 0;
  let c1 = 0;
  let c2 = 0;
  let s0 = 0;
  let s1 = 0;
  let r0 = 0;
  let r1 = 0;
  let r2s = 0;
  for (let h = 0; h < m; h++) {
    const o = hits[h];
    const dx = rec[o] - xi;
    const dy = rec[o + 1] - yi;
    const dz = rec[o + 2] - zi;
    const rh2 = dx * dx + dy * dy;
    const r2 = rh2 + dz * dz;
    let w: number;
    if (exact) w = phi(Math.sqrt(r2), sigma);
    else {
      const t = r2 * tScale + PHI_CLAMPED_BIAS;
      let kt = t | 0;
      kt &= ~(kt >> 31); // max(kt, 0): below sigma/2 the first node, exactly 1
      const e = kt << 1; // kt is small: a shift, where 2 * kt would check for overflow
      w = table[e] + (t - kt) * table[e + 1];
    }
    const dvx = rec[o + 3] - vxi;
    const dvy = rec[o + 4] - vyi;
    const dvz = rec[o + 5] - vzi;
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
    c0 += cx;
    c1 += cy;
    c2 += cz;
    s0 += sx;
    s1 += sy;
    rec[o + N] += 1;
    rec[o + SUMS] -= cx;
    rec[o + SUMS + 1] -= cy;
    rec[o + SUMS + 2] -= cz;
    rec[o + SUMS + 3] -= sx;
    rec[o + SUMS + 4] -= sy;
    if (r2 < range2) {
      // rare (within repulsionRange * minSeparation): a branch costs less than the terms
      let rx: number;
      let ry = 0;
      let rz = 0;
      const r = Math.sqrt(r2);
      if (r > 1e-6) {
        const closing = -(dvx * dx + dvy * dy + dvz * dz) / r;
        const kr = (kRepulsion * (range / r - 1) + (closing > 0 ? kClosing * closing : 0)) / r;
        rx = -kr * dx;
        ry = -kr * dy;
        rz = -kr * dz;
      } else {
        rx = rec[oi + ID] < rec[o + ID] ? -kRepulsion : kRepulsion; // coincident: the lower index goes west
      }
      r0 += rx;
      r1 += ry;
      r2s += rz;
      rec[o + SUMS + 5] -= rx;
      rec[o + SUMS + 6] -= ry;
      rec[o + SUMS + 7] -= rz;
    }
  }
  rec[oi + N] += m;
  rec[oi + SUMS] += c0;
  rec[oi + SUMS + 1] += c1;
  rec[oi + SUMS + 2] += c2;
  rec[oi + SUMS + 3] += s0;
  rec[oi + SUMS + 4] += s1;
  rec[oi + SUMS + 5] += r0;
  rec[oi + SUMS + 6] += r1;
  rec[oi + SUMS + 7] += r2s;
}
