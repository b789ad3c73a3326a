import type { ConvoyParams } from '@cam/protocol';
import { phi } from './phi';

// The N-convoy model, for one agent i:
//
//   x_i' = v_i
//   v_i' = beta * sum_j zeta_ij * phi(|x_i - x_j|) * (v_j - v_i) + l_i
//
// zeta_ij is the connection graph: 1 when j connects to i, else 0; the leader is connected to
// nobody (zeta_Lj = 0): it follows the route and the others follow it. `params.coupling` chooses
// how the consensus sum is weighed: 'sum' is eq. (1) as written; 'mean' (the default) divides it by
// n_i, the connected members within sigma of i (the Motsch-Tadmor normalisation), so the consensus
// gain does not grow with the crowd. Three agents within sigma/2 with velocities 0, 1 and 2 m/s give
// the first one beta * 3 m/s^2 under 'sum' and beta * 1.5 m/s^2 under 'mean'.
// l_i = attraction + repulsion + leadership:
//   spacing:    phi-weighted horizontal spring to each neighbour towards the desired `spacing`
//   repulsion:  kRepulsion * (R / r - 1) + kClosing * closing speed, inside R = repulsionRange *
//               minSeparation, every neighbour counted (not averaged) so a crowd cannot push through
//   leadership: leader: kLeader * (v_route - v_i); follower: kFollow * (v_L - v_i), a pull to the
//               leader's altitude and, beyond the cohesion radius, towards the leader's position.
//
// Arrays are flat [x0, y0, z0, x1, ...]; the function allocates nothing.

/** Defaults for a convoy of 2 to 20 VTOL air taxis (metres, 1/s). */
export const DEFAULT_CONVOY_PARAMS: Readonly<ConvoyParams> = Object.freeze({
  beta: 1,
  sigma: 250,
  spacing: 80,
  minSeparation: 30,
});

/** Gains of the leadership, attraction and repulsion terms of l_i. */
export interface ConvoyGains {
  /** Leader: pull towards the route velocity, 1/s. */
  kLeader: number;
  /** Follower: pull towards the leader's velocity, 1/s. */
  kFollow: number;
  /** Spacing spring, 1/s^2. */
  kSpacing: number;
  /** Follower: pull towards the leader's altitude, 1/s^2. */
  kAltitude: number;
  /** Follower: pull towards the leader's position beyond the cohesion radius, 1/s^2. */
  kCohesion: number;
  /** Repulsion scale, m/s^2. */
  kRepulsion: number;
  /** Repulsion acts within repulsionRange * minSeparation (keep it below the spacing). */
  repulsionRange: number;
  /** Extra repulsion per m/s of closing speed inside that range, 1/s. */
  kClosing: number;
}

export const DEFAULT_CONVOY_GAINS: Readonly<ConvoyGains> = Object.freeze({
  kLeader: 0.6,
  kFollow: 0.4,
  kSpacing: 0.04,
  kAltitude: 0.05,
  kCohesion: 0.02,
  kRepulsion: 4,
  repulsionRange: 2.6,
  kClosing: 2,
});

/**
 * Role of an agent in its convoy. FollowerBlind: knows nothing of its leader (out of reach), so
 * consensus, spacing and repulsion only. Follower: `ref` holds the leader's [x, y, z, vx, vy, vz].
 * Leader: `ref[3..5]` holds the route velocity.
 */
export const ConvoyRole = { FollowerBlind: 0, Follower: 1, Leader: 2 } as const;
export type ConvoyRole = (typeof ConvoyRole)[keyof typeof ConvoyRole];

/** Radius within which followers gather without being pulled to the leader, metres. */
export function cohesionRadius(params: Readonly<ConvoyParams>, members: number): number {
  return params.spacing * Math.sqrt(Math.max(1, members));
}

/** Per-agent sums of the pair terms, stride SUM_STRIDE: consensus xyz, spacing xy, repulsion xyz, n. */
export const SUM_STRIDE = 9;

/**
 * Adds the pair terms of agents i and j to i's sums (and, when `both`, the mirrored terms to j's:
 * every pair term is antisymmetric, so one evaluation serves both). Nothing is added beyond sigma.
 * `linked` false (zeta_ij = 0): repulsion only; consensus, spacing and the count n_i are left out.
 */
export function addPair(
  i: number,
  j: number,
  pos: Float64Array,
  vel: Float64Array,
  params: Readonly<ConvoyParams>,
  gains: Readonly<ConvoyGains>,
  sums: Float64Array,
  both: boolean,
  linked = true,
): void {
  const dx = pos[3 * j] - pos[3 * i];
  const dy = pos[3 * j + 1] - pos[3 * i + 1];
  const dz = pos[3 * j + 2] - pos[3 * i + 2];
  const r2 = dx * dx + dy * dy + dz * dz;
  const sigma = params.sigma;
  if (r2 >= sigma * sigma) return;
  const r = Math.sqrt(r2);
  const w = phi(r, sigma);
  const dvx = vel[3 * j] - vel[3 * i];
  const dvy = vel[3 * j + 1] - vel[3 * i + 1];
  const dvz = vel[3 * j + 2] - vel[3 * i + 2];
  // consensus
  const cx = w * dvx;
  const cy = w * dvy;
  const cz = w * dvz;
  // spacing spring, horizontal
  let sx = 0;
  let sy = 0;
  const rh = Math.sqrt(dx * dx + dy * dy);
  if (rh > 1e-9) {
    const k = (w * (rh - params.spacing)) / rh;
    sx = k * dx;
    sy = k * dy;
  }
  // repulsion: (R / r - 1), plus the closing speed
  let rx = 0;
  let ry = 0;
  let rz = 0;
  const range = gains.repulsionRange * params.minSeparation;
  if (r < range) {
    if (r > 1e-6) {
      const closing = -(dvx * dx + dvy * dy + dvz * dz) / r;
      const k = (gains.kRepulsion * (range / r - 1) + (closing > 0 ? gains.kClosing * closing : 0)) / r;
      rx = -k * dx;
      ry = -k * dy;
      rz = -k * dz;
    } else {
      rx = i < j ? -gains.kRepulsion : gains.kRepulsion; // coincident: the lower index goes west
    }
  }
  let o = SUM_STRIDE * i;
  if (!linked) {
    sums[o + 5] += rx;
    sums[o + 6] += ry;
    sums[o + 7] += rz;
    return;
  }
  sums[o] += cx;
  sums[o + 1] += cy;
  sums[o + 2] += cz;
  sums[o + 3] += sx;
  sums[o + 4] += sy;
  sums[o + 5] += rx;
  sums[o + 6] += ry;
  sums[o + 7] += rz;
  sums[o + 8] += 1;
  if (!both) return;
  o = SUM_STRIDE * j;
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

/** Turns agent i's sums into its acceleration (out[o..o+2]): normalisation, leadership terms. */
export function finishAcceleration(
  i: number,
  pos: Float64Array,
  vel: Float64Array,
  sums: Float64Array,
  params: Readonly<ConvoyParams>,
  gains: Readonly<ConvoyGains>,
  role: ConvoyRole,
  ref: Float64Array,
  cohesion: number,
  out: Float64Array,
  o: number,
): void {
  const s = SUM_STRIDE * i;
  const vxi = vel[3 * i];
  const vyi = vel[3 * i + 1];
  const vzi = vel[3 * i + 2];
  let ax = sums[s + 5];
  let ay = sums[s + 6];
  let az = sums[s + 7];
  if (role === ConvoyRole.Leader) {
    ax += gains.kLeader * (ref[3] - vxi);
    ay += gains.kLeader * (ref[4] - vyi);
    az += gains.kLeader * (ref[5] - vzi);
  } else {
    const n = sums[s + 8];
    if (n > 0) {
      // The spacing spring (an l_i term) is always averaged; the consensus term follows `coupling`.
      const mean = 1 / n;
      const b = params.coupling === 'sum' ? params.beta : params.beta * mean;
      ax += b * sums[s] + gains.kSpacing * mean * sums[s + 3];
      ay += b * sums[s + 1] + gains.kSpacing * mean * sums[s + 4];
      az += b * sums[s + 2];
    }
    if (role === ConvoyRole.Follower) {
      ax += gains.kFollow * (ref[3] - vxi);
      ay += gains.kFollow * (ref[4] - vyi);
      az += gains.kFollow * (ref[5] - vzi) + gains.kAltitude * (ref[2] - pos[3 * i + 2]);
      const dx = ref[0] - pos[3 * i];
      const dy = ref[1] - pos[3 * i + 1];
      const d = Math.sqrt(dx * dx + dy * dy);
      if (d > cohesion) {
        const k = (gains.kCohesion * (d - cohesion)) / d;
        ax += k * dx;
        ay += k * dy;
      }
    }
  }
  out[o] = ax;
  out[o + 1] = ay;
  out[o + 2] = az;
}

/**
 * Acceleration of agent i from the N-convoy model, written to out[o..o+2].
 * `candidates[0..count)` are indices that may lie within sigma (a spatial-hash query, or everyone);
 * i itself may be among them. `sums` is scratch space of at least SUM_STRIDE * (i + 1) numbers.
 * `zeta` (n x n, row i = whom i hears; see convoyGraph.ts) restricts the links; null: everyone.
 */
export function convoyAcceleration(
  i: number,
  pos: Float64Array,
  vel: Float64Array,
  candidates: Int32Array,
  count: number,
  params: Readonly<ConvoyParams>,
  gains: Readonly<ConvoyGains>,
  role: ConvoyRole,
  ref: Float64Array,
  cohesion: number,
  sums: Float64Array,
  out: Float64Array,
  o: number,
  zeta: Uint8Array | null = null,
  n = 0,
): void {
  sums.fill(0, SUM_STRIDE * i, SUM_STRIDE * (i + 1));
  for (let c = 0; c < count; c++) {
    const j = candidates[c];
    if (j !== i) addPair(i, j, pos, vel, params, gains, sums, false, zeta === null || zeta[i * n + j] === 1);
  }
  finishAcceleration(i, pos, vel, sums, params, gains, role, ref, cohesion, out, o);
}
