import type { ConvoyParams, Vec3 } from '@cam/protocol';
import { type ConvoyGains, ConvoyRole, DEFAULT_CONVOY_GAINS, cohesionRadius, convoyAcceleration } from './convoy';
import { type RouteProgress, routeVelocity } from './route';
import { SpatialHash } from './spatialHash';

// A whole convoy in flat typed arrays, stepped in one pass: the large-N form of the model (the
// benchmark, scale tests). Agent 0 leads along `route`. Vehicle limits are a plain acceleration and
// speed bound here; AgentHost runs the full vehicle models. A step allocates nothing.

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
  private readonly all: Int32Array;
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
    this.all = new Int32Array(n);
    for (let i = 0; i < n; i++) this.all[i] = i;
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
    if (!naive) this.hash.build(pos, n);
    for (let i = 0; i < n; i++) {
      let role: ConvoyRole;
      if (i === 0) {
        role = ConvoyRole.Leader;
        ref[3] = this.rv[0];
        ref[4] = this.rv[1];
        ref[5] = this.rv[2];
      } else {
        role = ConvoyRole.Follower;
        ref[0] = pos[0];
        ref[1] = pos[1];
        ref[2] = pos[2];
        ref[3] = vel[0];
        ref[4] = vel[1];
        ref[5] = vel[2];
      }
      let count = n;
      let cand = this.all;
      if (!naive) {
        count = this.hash.query(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], this.cand);
        cand = this.cand;
      }
      convoyAcceleration(i, pos, vel, cand, count, params, this.gains, role, ref, this.cohesion, acc, 3 * i);
    }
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
