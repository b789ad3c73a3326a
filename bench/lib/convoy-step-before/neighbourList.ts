// The convoy step (ConvoySwarm, ThreadedConvoySwarm) as it was before the step was cut into a gather
// phase with the validity boxes, lanes finished as they come, builds on the threads and skipped
// partners: kept only as the same-run baseline of bench/convoy-step.ts. Do not import it elsewhere.

import { CellList } from '../../../packages/sim/src/cellList';

// A neighbour list reused across steps (a Verlet list). A build sorts the points by cell (a CellList
// with cell = cutoff + skin) and keeps, for each sorted slot, the later slots of its forward half
// within cutoff + skin: every pair of points at most cutoff + skin apart is listed exactly once.
// The list stays valid while no pair can have closed in by `skin` since the build.
//
// Why that test is exact: let u_k be point k's displacement since the build and c any vector (here
// the centre of the displacements' bounding box: a convoy moving as one has a small spread around
// it, however far it flew). For every pair |u_i - u_j| <= |u_i - c| + |u_j - c| <= 2 max_k |u_k - c|,
// and a pair within `cutoff` now was within cutoff + |u_i - u_j| at the build. So while
// 2 max_k |u_k - c| < skin, every pair within cutoff is in the list; the caller still checks the
// distance of each listed pair. A margin of 1 mm covers rounding at any coordinate a CellList takes.
// `update` rebuilds when the test fails (or on the first call, or when the count changed).
//
// The slots keep the order of the last build; the caller copies its points into that order each
// step (struct of arrays), so the listed partners of a slot are near it in memory.

const MARGIN = 1e-3;

export class NeighbourList {
  readonly cutoff: number;
  readonly skin: number;
  private readonly cells: CellList;
  /** order[s]: the point in slot s, as of the last build. */
  order = new Int32Array(0);
  /** Partners of slot s: partner[start[s] .. start[s + 1]), slots within cutoff + skin at the build. */
  start = new Int32Array(1);
  partner = new Int32Array(0);
  private ref = new Float64Array(0);
  private sx = new Float64Array(0);
  private sy = new Float64Array(0);
  private sz = new Float64Array(0);
  private readonly box = new Float64Array(6);
  private count_ = -1;
  private builds_ = 0;

  constructor(cutoff: number, skin: number) {
    if (!(cutoff > 0) || !Number.isFinite(cutoff)) throw new Error(`NeighbourList: cutoff must be a positive finite number, got ${cutoff}`);
    if (!(skin >= 0) || !Number.isFinite(skin)) throw new Error(`NeighbourList: skin must be a finite number >= 0, got ${skin}`);
    this.cutoff = cutoff;
    this.skin = skin;
    this.cells = new CellList(cutoff + skin);
  }

  /** Builds so far (a step that reused the list did not build). */
  get builds(): number {
    return this.builds_;
  }

  /** Listed pairs (within cutoff + skin at the last build). */
  get pairs(): number {
    return this.count_ < 0 ? 0 : this.start[this.count_];
  }

  /** Makes the list valid for the first `count` points of `positions`; returns true when it rebuilt. */
  update(positions: Float64Array, count: number): boolean {
    if (count === this.count_ && this.stillValid(positions, count)) return false;
    this.build(positions, count);
    return true;
  }

  /** 2 max |u_k - c| + margin < skin (see the header). */
  private stillValid(positions: Float64Array, count: number): boolean {
    const box = this.box;
    displacementBox(positions, this.ref, count, box);
    // Not finite (a NaN or an infinite coordinate): rebuild, and let the CellList name the point.
    if (!(box[3] - box[0] < Infinity && box[4] - box[1] < Infinity && box[5] - box[2] < Infinity)) return false;
    const worst = largestDeviation(positions, this.ref, count, 0.5 * (box[0] + box[3]), 0.5 * (box[1] + box[4]), 0.5 * (box[2] + box[5]));
    return 2 * Math.sqrt(worst) + MARGIN < this.skin; // false for NaN: rebuild
  }

  private build(positions: Float64Array, count: number): void {
    const cells = this.cells;
    cells.build(positions, count);
    if (this.order.length < count) {
      this.order = new Int32Array(count);
      this.start = new Int32Array(count + 1);
      this.ref = new Float64Array(3 * count);
      this.sx = new Float64Array(count);
      this.sy = new Float64Array(count);
      this.sz = new Float64Array(count);
    }
    const { order, start, sx, sy, sz } = this;
    order.set(cells.order.subarray(0, count));
    this.ref.set(positions.subarray(0, 3 * count));
    this.count_ = count;
    this.builds_++;
    gatherPositions(positions, order, count, sx, sy, sz);
    const reach = this.cutoff + this.skin;
    const reach2 = reach * reach;
    const { runStart, eastEnd, northStart, northEnd } = cells;
    let m = 0;
    start[0] = 0;
    for (let r = 0, runs = cells.runs; r < runs; r++) {
      const end = runStart[r + 1];
      const east = eastEnd[r];
      const n0 = northStart[r];
      const n1 = northEnd[r];
      for (let i = runStart[r]; i < end; i++) {
        // Room for every candidate: the scan writes each one and advances past those within reach.
        const need = m + (east - i - 1) + (n1 - n0);
        if (need > this.partner.length) {
          const grown = new Int32Array(Math.max(need, 2 * this.partner.length, 1024));
          grown.set(this.partner.subarray(0, m));
          this.partner = grown;
        }
        m = scan(sx, sy, sz, reach2, i, i + 1, east, this.partner, m);
        m = scan(sx, sy, sz, reach2, i, n0, n1, this.partner, m);
        start[i + 1] = m;
      }
    }
  }
}

/** Positions in slot order. */
function gatherPositions(positions: Float64Array, order: Int32Array, count: number, x: Float64Array, y: Float64Array, z: Float64Array): void {
  for (let s = 0; s < count; s++) {
    const o = 3 * order[s];
    x[s] = positions[o];
    y[s] = positions[o + 1];
    z[s] = positions[o + 2];
  }
}

/** Appends the slots of [j0, j1) within sqrt(reach2) of slot i to `out` from m on; returns the new end. */
function scan(x: Float64Array, y: Float64Array, z: Float64Array, reach2: number, i: number, j0: number, j1: number, out: Int32Array, m: number): number {
  const xi = x[i];
  const yi = y[i];
  const zi = z[i];
  for (let j = j0; j < j1; j++) {
    const dx = x[j] - xi;
    const dy = y[j] - yi;
    const dz = z[j] - zi;
    // Branch-free: most candidates fail, in no pattern a predictor could learn.
    out[m] = j;
    m += +(dx * dx + dy * dy + dz * dz < reach2);
  }
  return m;
}

// The two passes of the validity test, each a loop with nothing after it (see ConvoySwarm.step).

/** Bounding box [lo x, lo y, lo z, hi x, hi y, hi z] of the displacements positions - ref. */
function displacementBox(positions: Float64Array, ref: Float64Array, count: number, box: Float64Array): void {
  let loX = Infinity;
  let loY = Infinity;
  let loZ = Infinity;
  let hiX = -Infinity;
  let hiY = -Infinity;
  let hiZ = -Infinity;
  for (let o = 0; o < 3 * count; o += 3) {
    const ux = positions[o] - ref[o];
    const uy = positions[o + 1] - ref[o + 1];
    const uz = positions[o + 2] - ref[o + 2];
    if (ux < loX) loX = ux;
    if (ux > hiX) hiX = ux;
    if (uy < loY) loY = uy;
    if (uy > hiY) hiY = uy;
    if (uz < loZ) loZ = uz;
    if (uz > hiZ) hiZ = uz;
    // stored on every pass, not once after the loop: code after a hot loop can lack type feedback
    // when V8 compiles the loop on its first run, and then deoptimises on every call
    box[0] = loX;
    box[1] = loY;
    box[2] = loZ;
    box[3] = hiX;
    box[4] = hiY;
    box[5] = hiZ;
  }
}

/** Largest squared distance of a displacement from (cx, cy, cz); NaN when a coordinate is not finite. */
function largestDeviation(positions: Float64Array, ref: Float64Array, count: number, cx: number, cy: number, cz: number): number {
  let worst = 0;
  let total = 0; // a NaN escapes every comparison; it does not escape a sum
  for (let o = 0; o < 3 * count; o += 3) {
    const ex = positions[o] - ref[o] - cx;
    const ey = positions[o + 1] - ref[o + 1] - cy;
    const ez = positions[o + 2] - ref[o + 2] - cz;
    const e2 = ex * ex + ey * ey + ez * ez;
    total += e2;
    if (e2 > worst) worst = e2;
  }
  return total < Infinity ? worst : Number.NaN;
}
