// A cell-sorted index of points for pair sweeps: each step the points are counting-sorted by their
// east-north cell (cell size = sigma), cells row by row, so the points of one cell occupy one
// contiguous run of `order` and a cell's forward half of neighbours is two contiguous slices. A sweep
// reads those slices: no per-point candidate lists, no allocation after the first build.
//
// Occupied cells are found through an open-addressing table keyed by the exact cell coordinates, so
// two cells never share a run (unlike hash buckets) and a neighbour cell is looked up once per cell,
// not once per point. Runs are numbered in order of first appearance: the same input gives the same
// order, so sweeps are deterministic.

const EMPTY = -1;
/** Cell coordinates must stay below this in magnitude: row * KEY_ROW + column is then exact. */
const MAX_CELL = 2 ** 25;
const KEY_ROW = 2 ** 27;

export class CellList {
  readonly cellSize: number;
  private readonly inv: number;
  /** order[k]: the point in sorted slot k. Runs are contiguous in it. */
  order = new Int32Array(0);
  /** Per run r: its cell coordinates and its slice order[runStart[r] .. runStart[r + 1]). */
  runStart = new Int32Array(1);
  private runX = new Int32Array(0);
  private runY = new Int32Array(0);
  /**
   * Per run k (in sorted order): the forward half of its cell as two slices of `order`:
   * [its own slot + 1, eastEnd[k]) covers the rest of its cell and the cell east of it,
   * [northStart[k], northEnd[k]) the three cells of the row north of it (empty when equal).
   */
  eastEnd = new Int32Array(0);
  northStart = new Int32Array(0);
  northEnd = new Int32Array(0);
  private keys = new Float64Array(0);
  private rank = new Int32Array(0);
  private byRank = new Int32Array(0);
  private size_ = new Int32Array(0);
  private cursor = new Int32Array(0);
  private pointRun = new Int32Array(0);
  private table = new Int32Array(0);
  private tableMask = 0;
  private runs_ = 0;
  private count_ = 0;

  constructor(cellSize: number) {
    if (!(cellSize > 0) || !Number.isFinite(cellSize)) {
      throw new Error(`CellList: cellSize must be a positive finite number, got ${cellSize}`);
    }
    this.cellSize = cellSize;
    this.inv = 1 / cellSize;
  }

  /** Number of occupied cells (runs) after the last build. */
  get runs(): number {
    return this.runs_;
  }

  /** Number of indexed points. */
  get size(): number {
    return this.count_;
  }

  private slot(cx: number, cy: number): number {
    let h = (Math.imul(cx, 0x9e3779b1) + Math.imul(cy, 0x85ebca77)) | 0;
    h ^= h >>> 16;
    h = Math.imul(h, 0x7feb352d);
    h ^= h >>> 15;
    return h & this.tableMask;
  }

  /** Run of cell (cx, cy), or -1 when no point lies in it. */
  private find(cx: number, cy: number): number {
    const table = this.table;
    const mask = this.tableMask;
    for (let s = this.slot(cx, cy); ; s = (s + 1) & mask) {
      const r = table[s];
      if (r === EMPTY) return EMPTY;
      if (this.runX[r] === cx && this.runY[r] === cy) return r;
    }
  }

  /** Indexes the first `count` points of `positions` (3 numbers per point). */
  build(positions: Float64Array, count: number): void {
    if (this.order.length < count) {
      const cap = Math.max(16, count + (count >> 1));
      this.order = new Int32Array(cap);
      this.pointRun = new Int32Array(cap);
      this.runX = new Int32Array(cap);
      this.runY = new Int32Array(cap);
      this.runStart = new Int32Array(cap + 1);
      this.eastEnd = new Int32Array(cap);
      this.northStart = new Int32Array(cap);
      this.northEnd = new Int32Array(cap);
      this.keys = new Float64Array(cap);
      this.rank = new Int32Array(cap);
      this.byRank = new Int32Array(cap);
      this.size_ = new Int32Array(cap);
      this.cursor = new Int32Array(cap);
    }
    // At most half full: probes stay short.
    let size = 16;
    while (size < 2 * count) size <<= 1;
    if (this.table.length !== size) this.table = new Int32Array(size);
    this.table.fill(EMPTY);
    this.tableMask = size - 1;
    this.count_ = count;
    const inv = this.inv;
    const table = this.table;
    const mask = this.tableMask;
    const runX = this.runX;
    const runY = this.runY;
    const runStart = this.runStart;
    const pointRun = this.pointRun;
    let runs = 0;
    // Pass 1: the run of every point, counted in runStart[r + 1].
    for (let i = 0; i < count; i++) {
      const cx = Math.floor(positions[3 * i] * inv);
      const cy = Math.floor(positions[3 * i + 1] * inv);
      if (!(Math.abs(cx) < MAX_CELL && Math.abs(cy) < MAX_CELL)) {
        throw new Error(`CellList: point ${i} at (${positions[3 * i]}, ${positions[3 * i + 1]}) is not finite or beyond ${MAX_CELL} cells from the origin`);
      }
      let s = this.slot(cx, cy);
      let r: number;
      for (;;) {
        r = table[s];
        if (r === EMPTY) {
          r = runs++;
          table[s] = r;
          runX[r] = cx;
          runY[r] = cy;
          runStart[r + 1] = 0;
          break;
        }
        if (runX[r] === cx && runY[r] === cy) break;
        s = (s + 1) & mask;
      }
      pointRun[i] = r;
      runStart[r + 1]++;
    }
    this.runs_ = runs;
    // Sort the runs row by row (north, then east): the cells E of a cell, and the three cells of the
    // row north of it, then sit next to it and next to each other, so a cell's forward half is two
    // contiguous slices of `order`. Keys fit a double exactly while |cell| < 2^25 (checked above).
    const keys = this.keys;
    for (let r = 0; r < runs; r++) keys[r] = runY[r] * KEY_ROW + runX[r];
    const sorted = keys.subarray(0, runs).sort(); // numeric, in place (the view is the one allocation)
    const rank = this.rank;
    // Run sizes were counted in runStart[r + 1]; move them to sorted positions.
    const runSize = this.size_;
    for (let r = 0; r < runs; r++) runSize[r] = runStart[r + 1];
    const byRank = this.byRank;
    for (let k = 0; k < runs; k++) {
      const key = sorted[k];
      const cy = Math.round(key / KEY_ROW); // |column| < KEY_ROW / 4
      const r = this.find(key - cy * KEY_ROW, cy);
      rank[r] = k;
      byRank[k] = r;
    }
    runStart[0] = 0;
    for (let k = 0; k < runs; k++) runStart[k + 1] = runStart[k] + runSize[byRank[k]];
    // Place the points, ascending index inside a run; `cursor` starts at each run's start.
    const order = this.order;
    const cursor = this.cursor;
    for (let k = 0; k < runs; k++) cursor[k] = runStart[k];
    for (let i = 0; i < count; i++) order[cursor[rank[pointRun[i]]]++] = i;
    // Forward half of a cell: its own points (pairs i < j), the cell E (1, 0), and the row north of it
    // (-1, 1), (0, 1), (1, 1). Over all cells every pair of points in the same or adjacent cells is
    // met exactly once.
    const eastEnd = this.eastEnd;
    const northStart = this.northStart;
    const northEnd = this.northEnd;
    for (let k = 0; k < runs; k++) {
      const r = byRank[k];
      const cx = runX[r];
      const cy = runY[r];
      const east = this.find(cx + 1, cy);
      eastEnd[k] = east === EMPTY ? runStart[k + 1] : runStart[k + 2]; // E is the next run when present
      let lo = EMPTY;
      let hi = EMPTY;
      for (let dx = -1; dx <= 1; dx++) {
        const n = this.find(cx + dx, cy + 1);
        if (n === EMPTY) continue;
        if (lo === EMPTY) lo = rank[n];
        hi = rank[n];
      }
      northStart[k] = lo === EMPTY ? 0 : runStart[lo];
      northEnd[k] = lo === EMPTY ? 0 : runStart[hi + 1];
    }
  }
}
