import { CellList } from './cellList';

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
// The box's diagonal bounds every |u_i - u_j| too, and is at least 2 max_k |u_k - c|: while it is
// inside the skin, the second pass over the points is skipped (the same answer). `update` rebuilds
// when the test fails (or on the first call, or when the count changed); `reusable` takes the box
// from the caller (ConvoySwarm's lanes take it while they copy the agents), and `rebuild` builds.
// A build may also be scanned in chunks on several threads (beginBuild, scanChunk, endBuild): the
// same list bit for bit.
//
// The slots keep the order of the last build; the caller copies its points into that order each
// step, so the listed partners of a slot are near it in memory.

const MARGIN = 1e-3;

/**
 * Numbers per displacement box: lowest x y z, highest x y z of the displacements since the build,
 * then their sum (x + y + z over every point: not finite when a coordinate is not), one spare.
 */
export const DISPLACEMENT_BOX = 8;

/** An empty displacement box at offset b (what a lane without slots reports). */
export function clearBox(box: Float64Array, b: number): void {
  box[b] = Infinity;
  box[b + 1] = Infinity;
  box[b + 2] = Infinity;
  box[b + 3] = -Infinity;
  box[b + 4] = -Infinity;
  box[b + 5] = -Infinity;
  box[b + 6] = 0;
  box[b + 7] = 0;
}

/** The box of `count` boxes (one per lane, DISPLACEMENT_BOX numbers each) into `out`: the same whatever the lanes. */
export function mergeBoxes(boxes: Float64Array, count: number, out: Float64Array): void {
  clearBox(out, 0);
  for (let l = 0; l < count; l++) {
    const b = DISPLACEMENT_BOX * l;
    for (let d = 0; d < 3; d++) {
      out[d] = Math.min(out[d], boxes[b + d]);
      out[3 + d] = Math.max(out[3 + d], boxes[b + 3 + d]);
    }
    out[6] += boxes[b + 6];
  }
}

export class NeighbourList {
  readonly cutoff: number;
  readonly skin: number;
  private readonly cells: CellList;
  /** order[s]: the point in slot s, as of the last build. */
  order = new Int32Array(0);
  private ref = new Float64Array(0);
  private readonly alloc: ArrayAllocator;
  private readonly scanBuffers: ScanBuffers;
  private chunks = 1;
  private readonly box = new Float64Array(DISPLACEMENT_BOX);
  private count_ = -1;
  private builds_ = 0;

  /** `alloc`: how the arrays a scan shares are allocated (plain arrays by default). */
  constructor(cutoff: number, skin: number, alloc: ArrayAllocator = PLAIN) {
    if (!(cutoff > 0) || !Number.isFinite(cutoff)) throw new Error(`NeighbourList: cutoff must be a positive finite number, got ${cutoff}`);
    if (!(skin >= 0) || !Number.isFinite(skin)) throw new Error(`NeighbourList: skin must be a finite number >= 0, got ${skin}`);
    this.cutoff = cutoff;
    this.skin = skin;
    this.cells = new CellList(cutoff + skin);
    this.alloc = alloc;
    const none = new Int32Array(0);
    const reach = cutoff + skin;
    this.scanBuffers = {
      reach2: reach * reach,
      runs: 0,
      sx: new Float64Array(0),
      sy: new Float64Array(0),
      sz: new Float64Array(0),
      runStart: none,
      eastEnd: none,
      northStart: none,
      northEnd: none,
      chunkRun: none,
      chunkBase: none,
      chunkEnd: none,
      start: new Int32Array(1),
      partner: none,
    };
  }

  /** Partners of slot s: partner[start[s] .. start[s + 1]), slots within cutoff + skin at the build. */
  get start(): Int32Array {
    return this.scanBuffers.start;
  }

  get partner(): Int32Array {
    return this.scanBuffers.partner;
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

  /**
   * Whether the list still holds for the first `count` points of `positions`, given the bounding box
   * of their displacements since the build (DISPLACEMENT_BOX layout, as the lanes of ConvoySwarm
   * gather it while they copy the agents: see mergeBoxes). False when the count changed or the list
   * was never built; then call rebuild.
   */
  reusable(positions: Float64Array, count: number, box: Float64Array): boolean {
    return count === this.count_ && this.holds(positions, count, box);
  }

  /** Builds the list for the first `count` points of `positions`. */
  rebuild(positions: Float64Array, count: number): void {
    this.build(positions, count);
  }

  /** 2 max |u_k - c| + margin < skin (see the header). */
  private stillValid(positions: Float64Array, count: number): boolean {
    const box = this.box;
    displacementBox(positions, this.ref, count, box);
    return this.holds(positions, count, box);
  }

  private holds(positions: Float64Array, count: number, box: Float64Array): boolean {
    const ex = box[3] - box[0];
    const ey = box[4] - box[1];
    const ez = box[5] - box[2];
    // Not finite (a NaN or an infinite coordinate): rebuild, and let the CellList name the point.
    // The sum catches a NaN, which escapes every comparison of the box.
    if (!(ex < Infinity && ey < Infinity && ez < Infinity && Math.abs(box[6]) < Infinity)) return false;
    // Every |u_i - u_j| is at most the box's diagonal, which is at least 2 max |u_k - c|: while it
    // is inside the skin, the second pass is not needed (the same answer, sooner).
    if (Math.sqrt(ex * ex + ey * ey + ez * ez) + MARGIN < this.skin) return true;
    const worst = largestDeviation(positions, this.ref, count, 0.5 * (box[0] + box[3]), 0.5 * (box[1] + box[4]), 0.5 * (box[2] + box[5]));
    return 2 * Math.sqrt(worst) + MARGIN < this.skin; // false for NaN: rebuild
  }

  private build(positions: Float64Array, count: number): void {
    const b = this.beginBuild(positions, count, 1);
    scanChunk(b, 0);
    this.endBuild();
  }

  /**
   * The first part of a build, for callers that scan in parallel: sorts the points by cell and
   * cuts the runs (cells) into `chunks` parts of about equal candidates. Then call scanChunk for
   * every chunk (in any order, on any thread: each writes its own range of `partner` and its own
   * slots' starts), then endBuild. rebuild does the three in one thread; the list is the same bit
   * for bit whatever the chunks.
   */
  beginBuild(positions: Float64Array, count: number, chunks: number): ScanBuffers {
    if (!(Number.isInteger(chunks) && chunks >= 1)) throw new Error(`NeighbourList: chunks must be a positive integer, got ${chunks}`);
    const cells = this.cells;
    cells.build(positions, count);
    const b = this.scanBuffers;
    const { alloc } = this;
    if (this.order.length < count) {
      this.order = new Int32Array(count);
      this.ref = new Float64Array(3 * count);
      b.start = alloc.int32(count + 1);
      b.sx = alloc.float64(count);
      b.sy = alloc.float64(count);
      b.sz = alloc.float64(count);
    }
    const runs = cells.runs;
    b.runs = runs;
    if (b.eastEnd.length < runs) {
      const cap = runs + (runs >> 1);
      b.runStart = alloc.int32(cap + 1);
      b.eastEnd = alloc.int32(cap);
      b.northStart = alloc.int32(cap);
      b.northEnd = alloc.int32(cap);
    }
    if (b.chunkRun.length < chunks + 1) {
      b.chunkRun = alloc.int32(chunks + 1);
      b.chunkBase = alloc.int32(chunks + 1);
      b.chunkEnd = alloc.int32(chunks);
    }
    this.chunks = chunks;
    const order = this.order;
    order.set(cells.order.subarray(0, count));
    this.ref.set(positions.subarray(0, 3 * count));
    gatherPositions(positions, order, count, b.sx, b.sy, b.sz);
    b.runStart.set(cells.runStart.subarray(0, runs + 1));
    b.eastEnd.set(cells.eastEnd.subarray(0, runs));
    b.northStart.set(cells.northStart.subarray(0, runs));
    b.northEnd.set(cells.northEnd.subarray(0, runs));
    const total = chunkRuns(b, runs, chunks);
    // room for every candidate: a chunk writes each one and advances past those within reach
    if (b.partner.length < total) b.partner = alloc.int32(Math.max(1024, total + (total >> 2)));
    b.start[0] = 0;
    return b;
  }

  /** The last part of a build: the chunks' partners moved together into one CSR list. */
  endBuild(): void {
    const b = this.scanBuffers;
    const { partner, start, runStart, chunkRun, chunkBase, chunkEnd } = b;
    let m = chunkEnd[0];
    for (let c = 1; c < this.chunks; c++) {
      const base = chunkBase[c];
      const shift = base - m;
      if (shift > 0) {
        partner.copyWithin(m, base, chunkEnd[c]);
        for (let i = runStart[chunkRun[c]], end = runStart[chunkRun[c + 1]]; i < end; i++) start[i + 1] -= shift;
      }
      m += chunkEnd[c] - base;
    }
    this.count_ = this.cells.size;
    this.builds_++;
  }
}

/** What a build's scan reads and writes: the arrays a NeighbourList's allocator gave (shared memory, for scans on worker threads). */
export interface ScanBuffers {
  /** (cutoff + skin)^2. */
  reach2: number;
  /** Positions in slot order. */
  sx: Float64Array;
  sy: Float64Array;
  sz: Float64Array;
  /** Occupied cells (runs) of the build. */
  runs: number;
  /** Per run (cell, sorted): its slots [runStart[r], runStart[r + 1]); [slot + 1, eastEnd[r]) and [northStart[r], northEnd[r]): its candidates (CellList). */
  runStart: Int32Array;
  eastEnd: Int32Array;
  northStart: Int32Array;
  northEnd: Int32Array;
  /** Chunk c: runs [chunkRun[c], chunkRun[c + 1]), partners written from chunkBase[c] up to chunkEnd[c]. */
  chunkRun: Int32Array;
  chunkBase: Int32Array;
  chunkEnd: Int32Array;
  /** The list (CSR): slot s's partners are partner[start[s] .. start[s + 1]). */
  start: Int32Array;
  partner: Int32Array;
}

/** Allocates the arrays a parallel scan shares (ConvoySwarm's lanes: SharedArrayBuffers on threads). */
export interface ArrayAllocator {
  float64(length: number): Float64Array;
  int32(length: number): Int32Array;
}

const PLAIN: ArrayAllocator = { float64: (length) => new Float64Array(length), int32: (length) => new Int32Array(length) };

/** Cuts runs [0, runs) into chunks of about equal candidates (fills chunkRun, chunkBase); returns the candidates in all. */
function chunkRuns(b: ScanBuffers, runs: number, chunks: number): number {
  const { runStart, eastEnd, northStart, northEnd, chunkRun, chunkBase } = b;
  let total = 0;
  for (let r = 0; r < runs; r++) total += runCandidates(runStart[r], runStart[r + 1], eastEnd[r], northEnd[r] - northStart[r]);
  chunkRun[0] = 0;
  chunkBase[0] = 0;
  let r = 0;
  let before = 0;
  for (let c = 1; c < chunks; c++) {
    const target = (total * c) / chunks;
    for (; r < runs && before < target; r++) before += runCandidates(runStart[r], runStart[r + 1], eastEnd[r], northEnd[r] - northStart[r]);
    chunkRun[c] = r;
    chunkBase[c] = before;
  }
  chunkRun[chunks] = runs;
  chunkBase[chunks] = total;
  return total;
}

/** Candidates of a run of slots [s0, s1): the rest of its own slice up to east, and the north slice, for each slot. */
function runCandidates(s0: number, s1: number, east: number, north: number): number {
  const z = s1 - s0;
  // sum over i in [s0, s1) of (east - i - 1) + north
  return z * (east - 1 + north) - (z * (s0 + s1 - 1)) / 2;
}

/** One chunk of a build's scan (see NeighbourList.beginBuild): the partners of its runs' slots, and their starts. */
export function scanChunk(b: ScanBuffers, c: number): void {
  const { sx, sy, sz, reach2, runStart, eastEnd, northStart, northEnd, start, partner } = b;
  let m = b.chunkBase[c];
  for (let r = b.chunkRun[c], r1 = b.chunkRun[c + 1]; r < r1; r++) {
    const end = runStart[r + 1];
    const east = eastEnd[r];
    const n0 = northStart[r];
    const n1 = northEnd[r];
    for (let i = runStart[r]; i < end; i++) {
      m = scan(sx, sy, sz, reach2, i, i + 1, east, partner, m);
      m = scan(sx, sy, sz, reach2, i, n0, n1, partner, m);
      start[i + 1] = m;
    }
  }
  b.chunkEnd[c] = m;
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

/** Displacement box (DISPLACEMENT_BOX layout) of positions - ref. */
function displacementBox(positions: Float64Array, ref: Float64Array, count: number, box: Float64Array): void {
  clearBox(box, 0);
  let loX = Infinity;
  let loY = Infinity;
  let loZ = Infinity;
  let hiX = -Infinity;
  let hiY = -Infinity;
  let hiZ = -Infinity;
  let total = 0;
  box[6] = 0;
  for (let o = 0; o < 3 * count; o += 3) {
    const ux = positions[o] - ref[o];
    const uy = positions[o + 1] - ref[o + 1];
    const uz = positions[o + 2] - ref[o + 2];
    total += ux + uy + uz;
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
    box[6] = total;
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
