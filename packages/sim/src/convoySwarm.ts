import type { ConvoyParams, Vec3 } from '@cam/protocol';
import { type ConvoyGains, ConvoyRole, DEFAULT_CONVOY_GAINS, SUM_STRIDE, addPair, cohesionRadius, finishAcceleration } from './convoy';
import { type RouteProgress, routeVelocity } from './route';
import { SpatialHash } from './spatialHash';

// A whole convoy in flat typed arrays, stepped in one pass: the large-N form of the model (the
// benchmark, scale tests). Agent 0 leads along `route`. Vehicle limits are a plain acceleration and
// speed bound here; AgentHost runs the full vehicle models. A step allocates nothing.
//
// Each pair within sigma is evaluated once and credited to both agents (the pair terms are
// antisymmetric): with the spatial hash, pairs come from each cell and its forward half of
// neighbour cells; naive, from all i < j.

export interface ConvoySwarmOptions {
  n: number;
  params: ConvoyParams;
  gains?: Partial<ConvoyGains>;
  route: Vec3[];
  speed: number;
  /** Acceleration and speed bounds, m/s^2 and m/s. */
  maxAccel: number;
  maxSpeed: number;
}

export class ConvoySwarm {
  readonly n: number;
  readonly pos: Float64Array;
  readonly vel: Float64Array;
  private readonly acc: Float64Array;
  private readonly cand: Int32Array;
  private readonly sums: Float64Array;
  private readonly ref = new Float64Array(6);
  private readonly rv = new Float64Array(3);
  private readonly lead = new Float64Array(3);
  private readonly hash: SpatialHash;
  private readonly progress: RouteProgress = { segment: 0 };
  private readonly gains: ConvoyGains;
  private readonly cohesion: number;

  constructor(readonly options: ConvoySwarmOptions) {
    const n = options.n;
    if (!Number.isInteger(n) || n < 1) throw new Error(`ConvoySwarm: n must be a positive integer, got ${n}`);
    this.n = n;
    this.pos = new Float64Array(3 * n);
    this.vel = new Float64Array(3 * n);
    this.acc = new Float64Array(3 * n);
    this.cand = new Int32Array(n);
    this.sums = new Float64Array(SUM_STRIDE * n);
    this.hash = new SpatialHash(options.params.sigma);
    this.gains = { ...DEFAULT_CONVOY_GAINS, ...options.gains };
    this.cohesion = cohesionRadius(options.params, n);
  }

  /** One step of dt seconds. `naive` scans all pairs instead of querying the spatial hash (same math). */
  step(dt: number, naive = false): void {
    const { n, pos, vel, acc, ref } = this;
    const { params, route, speed, maxAccel, maxSpeed } = this.options;
    this.lead[0] = pos[0];
    this.lead[1] = pos[1];
    this.lead[2] = pos[2];
    routeVelocity(route, this.progress, this.lead, speed, Math.max(100, 4 * speed), 0.5 * maxAccel, this.rv);
    const { sums, gains } = this;
    sums.fill(0);
    // Pairs beyond sigma contribute nothing: reject them here, before the call (most candidates).
    const sigma2 = params.sigma * params.sigma;
    if (naive) {
      for (let i = 0; i < n; i++) {
        const xi = pos[3 * i];
        const yi = pos[3 * i + 1];
        const zi = pos[3 * i + 2];
        for (let j = i + 1; j < n; j++) {
          const dx = pos[3 * j] - xi;
          const dy = pos[3 * j + 1] - yi;
          const dz = pos[3 * j + 2] - zi;
          if (dx * dx + dy * dy + dz * dz < sigma2) addPair(i, j, pos, vel, params, gains, sums, true);
        }
      }
    } else {
      this.hash.build(pos, n);
      const cand = this.cand;
      for (let i = 0; i < n; i++) {
        const xi = pos[3 * i];
        const yi = pos[3 * i + 1];
        const zi = pos[3 * i + 2];
        const count = this.hash.forwardNeighbours(i, cand);
        for (let c = 0; c < count; c++) {
          const j = cand[c];
          const dx = pos[3 * j] - xi;
          const dy = pos[3 * j + 1] - yi;
          const dz = pos[3 * j + 2] - zi;
          if (dx * dx + dy * dy + dz * dz < sigma2) addPair(i, j, pos, vel, params, gains, sums, true);
        }
      }
    }
    // Leader: route velocity. Followers: the leader's state.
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
      let vx = vel[o] + ax * dt;
      let vy = vel[o + 1] + ay * dt;
      let vz = vel[o + 2] + az * dt;
      const v = Math.sqrt(vx * vx + vy * vy + vz * vz);
      if (v > maxSpeed) {
        const s = maxSpeed / v;
        vx *= s;
        vy *= s;
        vz *= s;
      }
      vel[o] = vx;
      vel[o + 1] = vy;
      vel[o + 2] = vz;
      pos[o] += vx * dt;
      pos[o + 1] += vy * dt;
      pos[o + 2] += vz * dt;
    }
  }
}
