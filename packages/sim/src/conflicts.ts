import { CellList } from './cellList';

// State-based conflict detection (the method of BlueSky's `statebased` detector): every pair's
// straight-line projection over a lookahead T. With r = p_b - p_a and v = v_b - v_a (east-north):
//
//   tcpa = -(r . v) / |v|^2                       time of horizontal closest approach
//   dcpa = |r + v tcpa|                           horizontal distance then
//   horizontal conflict window: tcpa -+ sqrt(rpz^2 - dcpa^2) / |v|      (when dcpa < rpz)
//   vertical window: the times dz + dvz t crosses -hpz and +hpz         (dz = z_b - z_a)
//   tin = max(both entries), tout = min(both exits)
//   conflict when tin <= tout, tout > 0 and tin < T.
//
// With no relative horizontal (or vertical) motion the window is unbounded, (-inf, +inf), when the
// pair is inside the zone now, and empty otherwise. A loss of separation is the state now:
// horizontal distance < rpz and |dz| < hpz.
//
// Pairs come from a cell list whose cell is rpz + T * (twice the largest horizontal speed): a pair
// that can come within rpz horizontally during [0, T] is at most that far apart now, so it lies in
// the same or adjacent cells. Each such pair is evaluated once; cost O(N k), not O(N^2).

export interface ConflictParams {
  /** Protected zone radius, horizontal, m. */
  rpz: number;
  /** Protected zone half-height, m. */
  hpz: number;
  /** Projection horizon, s. */
  lookahead: number;
}

/** One predicted conflict between agents a < b (indices into the input). Times in s from now. */
export interface ConflictPair {
  a: number;
  b: number;
  tcpa: number;
  /** Horizontal distance at closest approach, m. */
  dcpa: number;
  /** Entry and exit of the conflict window; -Infinity / Infinity when unbounded. */
  tin: number;
  tout: number;
}

/** A loss of separation now between agents a < b; `distance` is horizontal, m. */
export interface LossPair {
  a: number;
  b: number;
  distance: number;
  /** Vertical distance, m (absolute). */
  dalt: number;
}

export interface Detection {
  conflicts: ConflictPair[];
  losses: LossPair[];
  /** Pairs whose conflict maths ran (the cost measure). */
  candidates: number;
}

/** Throws an Error naming the field when a parameter is not a positive finite number. */
export function checkConflictParams(p: Readonly<ConflictParams>): void {
  for (const field of ['rpz', 'hpz', 'lookahead'] as const) {
    const v = p[field];
    if (typeof v !== 'number' || !Number.isFinite(v) || !(v > 0)) {
      throw new Error(`conflict detection: ${field} must be a positive finite number, got ${String(v)}`);
    }
  }
}

/** Horizontal cell size that keeps every pair able to conflict within adjacent cells. */
export function conflictReach(p: Readonly<ConflictParams>, maxHorizontalSpeed: number): number {
  return p.rpz + 2 * maxHorizontalSpeed * p.lookahead;
}

/** Scratch of one pair evaluation, to avoid allocating for non-conflicts. */
const pairOut = new Float64Array(4);

/**
 * Conflict maths for one pair; positions (x, y, z) and velocities as plain numbers, b minus a.
 * Returns true and fills pairOut = [tcpa, dcpa, tin, tout] when the pair is in conflict.
 */
function pairConflict(
  dx: number, dy: number, dz: number, du: number, dv: number, dw: number,
  rpz2: number, hpz: number, lookahead: number,
): boolean {
  const vrel2 = du * du + dv * dv;
  let tcpa = 0;
  let dcpa2 = dx * dx + dy * dy;
  let tinH = -Infinity;
  let toutH = Infinity;
  if (vrel2 > 0) {
    tcpa = -(dx * du + dy * dv) / vrel2;
    const cx = dx + du * tcpa;
    const cy = dy + dv * tcpa;
    dcpa2 = cx * cx + cy * cy;
    if (!(dcpa2 < rpz2)) return false;
    const half = Math.sqrt((rpz2 - dcpa2) / vrel2);
    tinH = tcpa - half;
    toutH = tcpa + half;
  } else if (!(dcpa2 < rpz2)) return false;
  let tinV = -Infinity;
  let toutV = Infinity;
  if (dw !== 0) {
    const t1 = (-hpz - dz) / dw;
    const t2 = (hpz - dz) / dw;
    tinV = t1 < t2 ? t1 : t2;
    toutV = t1 < t2 ? t2 : t1;
  } else if (!(Math.abs(dz) < hpz)) return false;
  const tin = tinH > tinV ? tinH : tinV;
  const tout = toutH < toutV ? toutH : toutV;
  if (!(tin <= tout && tout > 0 && tin < lookahead)) return false;
  pairOut[0] = tcpa;
  pairOut[1] = Math.sqrt(dcpa2);
  pairOut[2] = tin;
  pairOut[3] = tout;
  return true;
}

const byPair = (p: { a: number; b: number }, q: { a: number; b: number }): number => p.a - q.a || p.b - q.b;

/**
 * A reusable detector over flat arrays: `pos` and `vel` hold 3 numbers per agent (ENU m, m/s).
 * Results are sorted by (a, b); the same input gives the same output.
 */
export class ConflictDetector {
  private cellList: CellList | null = null;
  private x = new Float64Array(0);
  private y = new Float64Array(0);
  private z = new Float64Array(0);
  private vx = new Float64Array(0);
  private vy = new Float64Array(0);
  private vz = new Float64Array(0);
  private id = new Int32Array(0);

  constructor(readonly params: Readonly<ConflictParams>) {
    checkConflictParams(params);
  }

  private ensure(n: number): void {
    if (this.x.length >= n) return;
    const cap = Math.max(16, n + (n >> 1));
    this.x = new Float64Array(cap);
    this.y = new Float64Array(cap);
    this.z = new Float64Array(cap);
    this.vx = new Float64Array(cap);
    this.vy = new Float64Array(cap);
    this.vz = new Float64Array(cap);
    this.id = new Int32Array(cap);
  }

  detect(pos: Float64Array, vel: Float64Array, count: number): Detection {
    if (pos.length < 3 * count || vel.length < 3 * count) {
      throw new Error(`conflict detection: pos and vel need 3 numbers per agent (${3 * count}), got ${pos.length} and ${vel.length}`);
    }
    const { rpz, hpz, lookahead } = this.params;
    let vmax = 0;
    for (let i = 0; i < count; i++) {
      const s = Math.hypot(vel[3 * i], vel[3 * i + 1]);
      if (!Number.isFinite(s) || !Number.isFinite(vel[3 * i + 2])) {
        throw new Error(`conflict detection: velocity of agent ${i} is not finite`);
      }
      if (s > vmax) vmax = s;
    }
    const reach = conflictReach(this.params, vmax);
    // A slightly larger cell keeps pairs at exactly `reach` inside the stencil despite rounding.
    const cellSize = reach * 1.000001;
    let cells = this.cellList;
    if (cells === null || cells.cellSize !== cellSize) cells = this.cellList = new CellList(cellSize);
    cells.build(pos, count);
    this.ensure(count);
    const { x, y, z, vx, vy, vz, id } = this;
    const order = cells.order;
    for (let s = 0; s < count; s++) {
      const i = order[s];
      x[s] = pos[3 * i];
      y[s] = pos[3 * i + 1];
      z[s] = pos[3 * i + 2];
      vx[s] = vel[3 * i];
      vy[s] = vel[3 * i + 1];
      vz[s] = vel[3 * i + 2];
      id[s] = i;
    }
    const out: Detection = { conflicts: [], losses: [], candidates: 0 };
    const reach2 = reach * reach;
    const { runStart, eastEnd, northStart, northEnd } = cells;
    for (let k = 0; k < cells.runs; k++) {
      const end = runStart[k + 1];
      for (let s = runStart[k]; s < end; s++) {
        this.sweep(out, s, s + 1, eastEnd[k], reach2);
        if (northStart[k] < northEnd[k]) this.sweep(out, s, northStart[k], northEnd[k], reach2);
      }
    }
    out.conflicts.sort(byPair);
    out.losses.sort(byPair);
    return out;
  }

  /** Slot s against slots [j0, j1). */
  private sweep(out: Detection, s: number, j0: number, j1: number, reach2: number): void {
    const { x, y, z, vx, vy, vz, id } = this;
    const { rpz, hpz, lookahead } = this.params;
    const rpz2 = rpz * rpz;
    const xs = x[s];
    const ys = y[s];
    for (let t = j0; t < j1; t++) {
      const dx = x[t] - xs;
      const dy = y[t] - ys;
      const d2 = dx * dx + dy * dy;
      if (d2 > reach2) continue;
      out.candidates++;
      const swap = id[t] < id[s];
      evaluate(out, swap ? id[t] : id[s], swap ? id[s] : id[t], swap ? -1 : 1,
        dx, dy, z[t] - z[s], vx[t] - vx[s], vy[t] - vy[s], vz[t] - vz[s], d2, rpz2, hpz, lookahead);
    }
  }
}

/** Records the pair (a < b); sign flips the differences so they are always b minus a. */
function evaluate(
  out: Detection, a: number, b: number, sign: number,
  dx: number, dy: number, dz: number, du: number, dv: number, dw: number,
  d2: number, rpz2: number, hpz: number, lookahead: number,
): void {
  if (d2 < rpz2 && Math.abs(dz) < hpz) out.losses.push({ a, b, distance: Math.sqrt(d2), dalt: Math.abs(dz) });
  if (pairConflict(sign * dx, sign * dy, sign * dz, sign * du, sign * dv, sign * dw, rpz2, hpz, lookahead)) {
    out.conflicts.push({ a, b, tcpa: pairOut[0], dcpa: pairOut[1], tin: pairOut[2], tout: pairOut[3] });
  }
}

/** The same detection over all pairs i < j: the O(N^2) reference for tests and benchmarks. */
export function detectConflictsAllPairs(pos: Float64Array, vel: Float64Array, count: number, params: Readonly<ConflictParams>): Detection {
  checkConflictParams(params);
  const { rpz, hpz, lookahead } = params;
  const rpz2 = rpz * rpz;
  const out: Detection = { conflicts: [], losses: [], candidates: 0 };
  for (let i = 0; i < count; i++) {
    const o = 3 * i;
    for (let j = i + 1; j < count; j++) {
      const q = 3 * j;
      const dx = pos[q] - pos[o];
      const dy = pos[q + 1] - pos[o + 1];
      out.candidates++;
      evaluate(out, i, j, 1, dx, dy, pos[q + 2] - pos[o + 2], vel[q] - vel[o], vel[q + 1] - vel[o + 1], vel[q + 2] - vel[o + 2],
        dx * dx + dy * dy, rpz2, hpz, lookahead);
    }
  }
  return out;
}

/** An agent's state as the CLI and services hand it over: local ENU metres and m/s. */
export interface ConflictState {
  id: string;
  position: readonly [number, number, number];
  velocity: readonly [number, number, number];
}

export interface NamedConflict {
  a: string;
  b: string;
  tcpa: number;
  dcpa: number;
  tin: number;
  tout: number;
}

export interface NamedLoss {
  a: string;
  b: string;
  distance: number;
}

/**
 * Detection over named states: each unordered pair once with a < b (string order), conflicts and
 * losses sorted by (a, b). Ids must be unique.
 */
export function detectStates(states: readonly ConflictState[], params: Readonly<ConflictParams>, detector = new ConflictDetector(params)): { conflicts: NamedConflict[]; losses: NamedLoss[] } {
  // Index agents in id order, so index order is id order and a < b carries over.
  const sorted = [...states].sort((p, q) => (p.id < q.id ? -1 : p.id > q.id ? 1 : 0));
  const n = sorted.length;
  const pos = new Float64Array(3 * n);
  const vel = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    if (i > 0 && sorted[i].id === sorted[i - 1].id) throw new Error(`conflict detection: duplicate id '${sorted[i].id}'`);
    for (let c = 0; c < 3; c++) {
      pos[3 * i + c] = sorted[i].position[c];
      vel[3 * i + c] = sorted[i].velocity[c];
    }
  }
  const d = detector.detect(pos, vel, n);
  return {
    conflicts: d.conflicts.map((c) => ({ a: sorted[c.a].id, b: sorted[c.b].id, tcpa: c.tcpa, dcpa: c.dcpa, tin: c.tin, tout: c.tout })),
    losses: d.losses.map((l) => ({ a: sorted[l.a].id, b: sorted[l.b].id, distance: l.distance })),
  };
}
