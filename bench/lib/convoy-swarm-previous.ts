// The previous ConvoySwarm step (perfect links, graph 'all'), kept for the benchmarks only: the
// baseline that bench/convoy-step.ts times next to today's ConvoySwarm in the same run. Each step
// it rebuilds a CellList with cell sigma, copies the agents into a cell-sorted struct-of-arrays
// frame, and sweeps each cell's forward half (two contiguous slices) with a filter pass (the
// candidates within sigma, collected into a hit list) and then the pair terms on the hits. Same
// maths and phi table as today's; it is not exported by @cam/sim and nothing ships it.
import type { ConvoyParams, Vec3 } from '@cam/protocol';
import { CellList } from '../../packages/sim/src/cellList';
import { type ConvoyGains, ConvoyRole, DEFAULT_CONVOY_GAINS, SUM_STRIDE, cohesionRadius, finishAcceleration } from '../../packages/sim/src/convoy';
import { type PairConstants, pairConstants } from '../../packages/sim/src/pairSweep';
import { PHI_TABLE, PHI_TABLE_SCALE, phi } from '../../packages/sim/src/phi';
import { type RouteProgress, routeVelocity } from '../../packages/sim/src/route';

export interface PreviousSwarmOptions {
  n: number;
  params: ConvoyParams;
  gains?: Partial<ConvoyGains>;
  route: Vec3[];
  speed: number;
  maxAccel: number;
  maxSpeed: number;
}

interface Frame {
  x: Float64Array;
  y: Float64Array;
  z: Float64Array;
  vx: Float64Array;
  vy: Float64Array;
  vz: Float64Array;
  id: Int32Array;
  sums: Float64Array;
  hits: Int32Array;
}

function within(f: Frame, sigma2: number, i: number, j0: number, j1: number, m: number): number {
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

function sweepPairs(f: Frame, k: PairConstants, i: number, a0: number, a1: number, b0: number, b1: number): void {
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

export class PreviousConvoySwarm {
  readonly n: number;
  readonly pos: Float64Array;
  readonly vel: Float64Array;
  private readonly acc: Float64Array;
  private readonly sums: Float64Array;
  private readonly ref = new Float64Array(6);
  private readonly rv = new Float64Array(3);
  private readonly lead = new Float64Array(3);
  private readonly cells: CellList;
  private readonly frame: Frame;
  private readonly progress: RouteProgress = { segment: 0 };
  private readonly gains: ConvoyGains;
  private readonly cohesion: number;

  constructor(readonly options: PreviousSwarmOptions) {
    const n = options.n;
    this.n = n;
    this.pos = new Float64Array(3 * n);
    this.vel = new Float64Array(3 * n);
    this.acc = new Float64Array(3 * n);
    this.sums = new Float64Array(SUM_STRIDE * n);
    this.cells = new CellList(options.params.sigma);
    this.frame = {
      x: new Float64Array(n),
      y: new Float64Array(n),
      z: new Float64Array(n),
      vx: new Float64Array(n),
      vy: new Float64Array(n),
      vz: new Float64Array(n),
      id: new Int32Array(n),
      sums: new Float64Array(SUM_STRIDE * n),
      hits: new Int32Array(n),
    };
    this.gains = { ...DEFAULT_CONVOY_GAINS, ...options.gains };
    this.cohesion = cohesionRadius(options.params, n);
  }

  get acceleration(): Float64Array {
    return this.acc;
  }

  step(dt: number): void {
    const { n, pos, vel, acc, ref, sums, gains, frame } = this;
    const { params, route, speed, maxAccel } = this.options;
    this.lead.set(pos.subarray(0, 3));
    routeVelocity(route, this.progress, this.lead, speed, Math.max(100, 4 * speed), 0.5 * maxAccel, this.rv);
    const k = pairConstants(params, gains, false);
    const cells = this.cells;
    cells.build(pos, n);
    const order = cells.order;
    const { x, y, z, vx, vy, vz, id } = frame;
    for (let s = 0; s < n; s++) {
      const i = order[s];
      const o = 3 * i;
      x[s] = pos[o];
      y[s] = pos[o + 1];
      z[s] = pos[o + 2];
      vx[s] = vel[o];
      vy[s] = vel[o + 1];
      vz[s] = vel[o + 2];
      id[s] = i;
    }
    frame.sums.fill(0);
    const { runStart, eastEnd, northStart, northEnd } = cells;
    for (let r = 0, runs = cells.runs; r < runs; r++) {
      const end = runStart[r + 1];
      for (let i = runStart[r]; i < end; i++) sweepPairs(frame, k, i, i + 1, eastEnd[r], northStart[r], northEnd[r]);
    }
    const src = frame.sums;
    for (let s = 0; s < n; s++) {
      const o = SUM_STRIDE * order[s];
      const q = SUM_STRIDE * s;
      for (let m = 0; m < SUM_STRIDE; m++) sums[o + m] = src[q + m];
    }
    ref[0] = pos[0];
    ref[1] = pos[1];
    ref[2] = pos[2];
    ref[3] = vel[0];
    ref[4] = vel[1];
    ref[5] = vel[2];
    for (let i = 1; i < n; i++) finishAcceleration(i, pos, vel, sums, params, gains, ConvoyRole.Follower, ref, this.cohesion, acc, 3 * i);
    ref[3] = this.rv[0];
    ref[4] = this.rv[1];
    ref[5] = this.rv[2];
    finishAcceleration(0, pos, vel, sums, params, gains, ConvoyRole.Leader, ref, this.cohesion, acc, 0);
    // Bound the accelerations and move every agent dt on.
    const { maxSpeed } = this.options;
    for (let i = 0; i < n; i++) {
      const o = 3 * i;
      let ax = acc[o];
      let ay = acc[o + 1];
      let az = acc[o + 2];
      const a = Math.sqrt(ax * ax + ay * ay + az * az);
      if (a > maxAccel) {
        const s = maxAccel / a;
        ax *= s;
        ay *= s;
        az *= s;
      }
      let vx1 = vel[o] + ax * dt;
      let vy1 = vel[o + 1] + ay * dt;
      let vz1 = vel[o + 2] + az * dt;
      const v = Math.sqrt(vx1 * vx1 + vy1 * vy1 + vz1 * vz1);
      if (v > maxSpeed) {
        const s = maxSpeed / v;
        vx1 *= s;
        vy1 *= s;
        vz1 *= s;
      }
      vel[o] = vx1;
      vel[o + 1] = vy1;
      vel[o + 2] = vz1;
      pos[o] += vx1 * dt;
      pos[o + 1] += vy1 * dt;
      pos[o + 2] += vz1 * dt;
    }
  }
}
