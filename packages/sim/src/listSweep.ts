import { SUM_STRIDE } from './convoy';
import type { PairConstants } from './pairSweep';
import { clearBox } from './neighbourList';
import { PHI_CLAMPED, PHI_CLAMPED_BIAS, PHI_CLAMPED_LAST, PHI_TABLE_SCALE, phi } from './phi';

// The pair terms of the N-convoy model over a neighbour list (neighbourList.ts): the same terms as
// sweepPairs (consensus phi * dv, the phi-weighted horizontal spacing spring, repulsion with closing
// speed), each pair evaluated once and credited to both agents.
//
// The agents sit in records of RECORD numbers, one per sorted slot: state and sums side by side,
// so a partner costs two adjacent cache lines (state, then the sums it is credited with) where
// separate arrays cost eight. One pass per slot runs the terms on every listed partner: phi comes
// from PHI_CLAMPED by r^2, clamped at both ends (exactly 1 for r <= sigma/2, within
// PHI_TABLE_ERROR of the exact phi in the band, exactly 0 from sigma on), so a partner the skin
// listed but that lies at or beyond sigma adds exact zeros (and 0 to n_i) without a branch:
// whether a listed partner is within sigma follows no pattern a predictor could learn. With the
// skin small (listed pairs about 1.3 x those within sigma) that costs less than a first pass that
// filters them out. A listed pair is at most sigma + 2 skin apart (neighbourList.ts), so the table
// index stays small.
//
// After the sweep, finishAndIntegrate turns the records' sums into accelerations and steps every
// agent in the same slot order.

/** Numbers per slot record: x y z vx vy vz, n_i, index | consensus xyz, spacing xy, repulsion xyz. */
export const RECORD = 16;
/** Offsets inside a record: n_i, the agent's index, the first of the 8 sums. */
export const REC_N = 6;
export const REC_ID = 7;
export const REC_SUMS = 8;
const N = REC_N;
const ID = REC_ID;
const SUMS = REC_SUMS;

/** Writes agent i's position and velocity into the record at offset o, with its id, and clears its sums. */
export function writeRecord(pos: Float64Array, vel: Float64Array, i: number, rec: Float64Array, o: number): void {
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

/** Copies the agents of slots [s0, s1) into their records (slot s holds agent order[s]) and clears the sums. */
export function gatherRecords(pos: Float64Array, vel: Float64Array, order: Int32Array, s0: number, s1: number, rec: Float64Array): void {
  for (let s = s0; s < s1; s++) writeRecord(pos, vel, order[s], rec, RECORD * s);
}

/**
 * gatherRecords that also takes the box of the agents' displacements since the list's build (`ref`:
 * their positions then, agent order) into box[b .. b + DISPLACEMENT_BOX), for the list's validity
 * test (neighbourList.ts): the copy reads every position anyway, so the test costs no pass of its
 * own, and each lane takes its own part.
 */
export function gatherChecked(pos: Float64Array, vel: Float64Array, ref: Float64Array, order: Int32Array, s0: number, s1: number, rec: Float64Array, box: Float64Array, b: number): void {
  clearBox(box, b);
  let loX = Infinity;
  let loY = Infinity;
  let loZ = Infinity;
  let hiX = -Infinity;
  let hiY = -Infinity;
  let hiZ = -Infinity;
  let total = 0;
  for (let s = s0; s < s1; s++) {
    const i = order[s];
    const a = 3 * i;
    const o = RECORD * s;
    const px = pos[a];
    const py = pos[a + 1];
    const pz = pos[a + 2];
    rec[o] = px;
    rec[o + 1] = py;
    rec[o + 2] = pz;
    rec[o + 3] = vel[a];
    rec[o + 4] = vel[a + 1];
    rec[o + 5] = vel[a + 2];
    rec[o + N] = 0;
    rec[o + ID] = i;
    for (let m = SUMS; m < RECORD; m++) rec[o + m] = 0;
    const ux = px - ref[a];
    const uy = py - ref[a + 1];
    const uz = pz - ref[a + 2];
    total += ux + uy + uz;
    if (ux < loX) loX = ux;
    if (ux > hiX) hiX = ux;
    if (uy < loY) loY = uy;
    if (uy > hiY) hiY = uy;
    if (uz < loZ) loZ = uz;
    if (uz > hiZ) hiZ = uz;
    // stored on every pass, not once after the loop (see ConvoySwarm.step)
    box[b] = loX;
    box[b + 1] = loY;
    box[b + 2] = loZ;
    box[b + 3] = hiX;
    box[b + 4] = hiY;
    box[b + 5] = hiZ;
    box[b + 6] = total;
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
 * sweepSlot for the slots [s0, s1) (a loop of its own: see ConvoySwarm.step). `offsets`: the list's
 * partners as record offsets (partnerOffsets: no multiply per pair; listLanes.ts may point some at
 * spill records).
 */
export function sweepList(rec: Float64Array, k: PairConstants, offsets: Int32Array, start: Int32Array, s0: number, s1: number): void {
  for (let s = s0; s < s1; s++) sweepSlot(rec, k, s, offsets, start[s], start[s + 1]);
}

/**
 * The pair terms of slot i with its listed partners (record offsets offsets[p0 .. p1)), phi from
 * the table (the exact phi with `exactPhi`: for checks against convoyRhs). A partner at or beyond sigma (and beyond the repulsion range) is skipped: its terms
 * would all be zeros, which leave every sum as it is (a sum starts at +0 and never becomes -0, so
 * adding a zero of either sign changes no bit). The branch mispredicts for some of those partners
 * (about 1 in 12 at the default skin, in no pattern), and still costs less than their terms.
 */
function sweepSlot(rec: Float64Array, k: PairConstants, i: number, offsets: Int32Array, p0: number, p1: number): void {
  if (p0 === p1) return;
  const oi = RECORD * i;
  const xi = rec[oi];
  const yi = rec[oi + 1];
  const zi = rec[oi + 2];
  const { spacing, range, range2, kRepulsion, kClosing, exact, sigma, sigma2 } = k;
  const tScale = k.invSigma2 * PHI_TABLE_SCALE;
  const table = PHI_CLAMPED;
  const vxi = rec[oi + 3];
  const vyi = rec[oi + 4];
  const vzi = rec[oi + 5];
  let m = 0;
  let c0 = 0;
  let c1 = 0;
  let c2 = 0;
  let s0 = 0;
  let s1 = 0;
  let r0 = 0;
  let r1 = 0;
  let r2s = 0;
  for (let p = p0; p < p1; p++) {
    const o = offsets[p];
    const dx = rec[o] - xi;
    const dy = rec[o + 1] - yi;
    const dz = rec[o + 2] - zi;
    const rh2 = dx * dx + dy * dy;
    const r2 = rh2 + dz * dz;
    if (r2 >= sigma2 && r2 >= range2) continue;
    const inside = +(r2 < sigma2);
    let w: number;
    if (exact) w = inside * phi(Math.sqrt(r2), sigma);
    else {
      const t = r2 * tScale + PHI_CLAMPED_BIAS;
      let kt = t | 0;
      kt &= ~(kt >> 31); // max(kt, 0): below sigma/2 the first node, exactly 1
      kt = Math.min(kt, PHI_CLAMPED_LAST); // beyond sigma: zeros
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
    m += inside;
    c0 += cx;
    c1 += cy;
    c2 += cz;
    s0 += sx;
    s1 += sy;
    rec[o + N] += inside;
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

/** What finishAndIntegrate needs besides the records: the model's constants and the leader's reference. */
export interface FinishConstants {
  /** Consensus gain before the 1 / n_i of coupling 'mean' (params.beta), and whether to divide by n_i. */
  beta: number;
  mean: boolean;
  kLeader: number;
  kFollow: number;
  kSpacing: number;
  kAltitude: number;
  kCohesion: number;
  cohesion: number;
  maxAccel: number;
  maxSpeed: number;
}

/**
 * The accelerations from the records' sums (finishAcceleration's arithmetic, in its order), then
 * the bounds and the step (ConvoySwarm.integrate's), slot by slot, written back to the agents'
 * arrays: one pass over the records where scatterSums, finishAcceleration and integrate made
 * three over agent-order arrays. `ref`: [leader position, leader velocity, route velocity], as
 * they were before the step (the followers' reference).
 */
export function finishAndIntegrate(rec: Float64Array, order: Int32Array, s0: number, s1: number, f: FinishConstants, ref: Float64Array, dt: number, pos: Float64Array, vel: Float64Array, acc: Float64Array): void {
  const { beta, mean, kLeader, kFollow, kSpacing, kAltitude, kCohesion, cohesion, maxAccel, maxSpeed } = f;
  const lx = ref[0];
  const ly = ref[1];
  const lz = ref[2];
  const lvx = ref[3];
  const lvy = ref[4];
  const lvz = ref[5];
  for (let s = s0; s < s1; s++) {
    const o = RECORD * s;
    const i = order[s];
    const a = 3 * i;
    const px = rec[o];
    const py = rec[o + 1];
    const pz = rec[o + 2];
    const vxi = rec[o + 3];
    const vyi = rec[o + 4];
    const vzi = rec[o + 5];
    let ax = rec[o + SUMS + 5];
    let ay = rec[o + SUMS + 6];
    let az = rec[o + SUMS + 7];
    if (i === 0) {
      ax += kLeader * (ref[6] - vxi);
      ay += kLeader * (ref[7] - vyi);
      az += kLeader * (ref[8] - vzi);
    } else {
      const count = rec[o + N];
      if (count > 0) {
        const inv = 1 / count;
        const b = mean ? beta * inv : beta;
        ax += b * rec[o + SUMS] + kSpacing * inv * rec[o + SUMS + 3];
        ay += b * rec[o + SUMS + 1] + kSpacing * inv * rec[o + SUMS + 4];
        az += b * rec[o + SUMS + 2];
      }
      ax += kFollow * (lvx - vxi);
      ay += kFollow * (lvy - vyi);
      az += kFollow * (lvz - vzi) + kAltitude * (lz - pz);
      const dx = lx - px;
      const dy = ly - py;
      const d = Math.sqrt(dx * dx + dy * dy);
      if (d > cohesion) {
        const k = (kCohesion * (d - cohesion)) / d;
        ax += k * dx;
        ay += k * dy;
      }
    }
    acc[a] = ax;
    acc[a + 1] = ay;
    acc[a + 2] = az;
    const am = Math.sqrt(ax * ax + ay * ay + az * az);
    if (am > maxAccel) {
      const k = maxAccel / am;
      ax *= k;
      ay *= k;
      az *= k;
    }
    let vx = vxi + ax * dt;
    let vy = vyi + ay * dt;
    let vz = vzi + az * dt;
    const v = Math.sqrt(vx * vx + vy * vy + vz * vz);
    if (v > maxSpeed) {
      const k = maxSpeed / v;
      vx *= k;
      vy *= k;
      vz *= k;
    }
    vel[a] = vx;
    vel[a + 1] = vy;
    vel[a + 2] = vz;
    pos[a] = px + vx * dt;
    pos[a + 1] = py + vy * dt;
    pos[a + 2] = pz + vz * dt;
  }
}
