// A uniform-grid spatial hash over points in a flat Float64Array [x0, y0, z0, x1, ...]. Rebuilt each
// step by counting sort (no per-point allocation); a query lists the points of the 3 x 3 columns of
// cells around a position, a superset of the points within one cell size. With cell size = sigma,
// neighbour search costs O(k) per agent instead of O(N).
//
// Cells are columns (east, north only): air traffic lives in thin layers, so indexing height too
// would triple the buckets a query reads while rejecting almost nothing. Callers check the 3-D
// distance anyway.

export class SpatialHash {
  readonly cellSize: number;
  private inv: number;
  private mask = 0;
  private starts = new Int32Array(0);
  private items = new Int32Array(0);
  private cellOf = new Int32Array(0);
  private cellX = new Int32Array(0);
  private cellY = new Int32Array(0);
  /** Per bucket: the last query that read it (different cells can share a bucket: read it once). */
  private stamp = new Int32Array(0);
  private query_ = 0;
  private count = 0;

  constructor(cellSize: number) {
    if (!(cellSize > 0) || !Number.isFinite(cellSize)) {
      throw new Error(`SpatialHash: cellSize must be a positive finite number, got ${cellSize}`);
    }
    this.cellSize = cellSize;
    this.inv = 1 / cellSize;
  }

  private bucket(cx: number, cy: number): number {
    // Mix the three cell coordinates, then a murmur-style finaliser: a plain XOR of products maps
    // mirrored cells such as (-1, 1) and (1, -1) to the same bucket.
    let h = (Math.imul(cx, 0x9e3779b1) + Math.imul(cy, 0x85ebca77)) | 0;
    h ^= h >>> 16;
    h = Math.imul(h, 0x7feb352d);
    h ^= h >>> 15;
    return h & this.mask;
  }

  /** Indexes the first `count` points of `positions` (3 numbers per point). */
  build(positions: Float64Array, count: number): void {
    if (this.items.length < count) {
      const cap = Math.max(16, count + (count >> 1));
      this.items = new Int32Array(cap);
      this.cellOf = new Int32Array(cap);
      this.cellX = new Int32Array(cap);
      this.cellY = new Int32Array(cap);
    }
    // About 4 buckets per point: a query reads 9 buckets, so collisions add ~9/4 stray candidates.
    let buckets = 16;
    while (buckets < 4 * count) buckets <<= 1;
    if (this.starts.length !== buckets + 1) {
      this.starts = new Int32Array(buckets + 1);
      this.stamp = new Int32Array(buckets);
      this.query_ = 0;
    } else this.starts.fill(0);
    this.mask = buckets - 1;
    this.count = count;
    const inv = this.inv;
    const starts = this.starts;
    const cellOf = this.cellOf;
    const cellX = this.cellX;
    const cellY = this.cellY;
    for (let i = 0; i < count; i++) {
      const cx = Math.floor(positions[3 * i] * inv);
      const cy = Math.floor(positions[3 * i + 1] * inv);
      cellX[i] = cx;
      cellY[i] = cy;
      const b = this.bucket(cx, cy);
      cellOf[i] = b;
      starts[b + 1]++;
    }
    for (let b = 0; b < buckets; b++) starts[b + 1] += starts[b];
    // Place backwards: each bucket's end cursor moves down to its start, keeping ascending order
    // inside a bucket. Afterwards starts[b + 1] holds bucket b's start; shift down by one slot.
    const items = this.items;
    for (let i = count - 1; i >= 0; i--) items[--starts[cellOf[i] + 1]] = i;
    for (let b = 0; b < buckets; b++) starts[b] = starts[b + 1];
    starts[buckets] = count;
  }

  /** Number of buckets of the table (a power of two). */
  get buckets(): number {
    return this.mask + 1;
  }

  /** Number of indexed points. */
  get size(): number {
    return this.count;
  }

  /**
   * Writes into `out` the indices of the points in the 3 x 3 cell columns around (x, y) and returns
   * how many. `out` must hold at least `size` entries. Includes the point itself if it is indexed.
   * `z` is accepted for symmetry and not used.
   */
  query(x: number, y: number, _z: number, out: Int32Array): number {
    const inv = this.inv;
    const cx = Math.floor(x * inv);
    const cy = Math.floor(y * inv);
    const starts = this.starts;
    const items = this.items;
    const stamp = this.stamp;
    let q = ++this.query_;
    if (q === 0x7fffffff) {
      stamp.fill(0);
      q = this.query_ = 1;
    }
    let n = 0;
    for (let dx = -1; dx <= 1; dx++) {
      for (let dy = -1; dy <= 1; dy++) {
        const b = this.bucket(cx + dx, cy + dy);
        if (stamp[b] === q) continue;
        stamp[b] = q;
        const end = starts[b + 1];
        for (let j = starts[b]; j < end; j++) out[n++] = items[j];
      }
    }
    return n;
  }

  /**
   * Half of the neighbourhood of indexed point i, for sweeps that evaluate each pair once: the points
   * of i's own cell with a higher index, and the points of 4 of its 8 neighbour cells (east, and the
   * three cells north of those). Over all i, every pair of points in the same or adjacent cells is
   * listed exactly once. Returns the count written to `out`.
   */
  forwardNeighbours(i: number, out: Int32Array): number {
    const cellX = this.cellX;
    const cellY = this.cellY;
    const starts = this.starts;
    const items = this.items;
    const cx = cellX[i];
    const cy = cellY[i];
    let n = 0;
    for (let c = 0; c < 5; c++) {
      // (0,0), (1,-1), (1,0), (1,1), (0,1)
      const fx = c === 0 ? cx : c === 4 ? cx : cx + 1;
      const fy = c === 0 ? cy : c === 4 ? cy + 1 : cy + c - 2;
      const b = this.bucket(fx, fy);
      const end = starts[b + 1];
      for (let k = starts[b]; k < end; k++) {
        const j = items[k];
        // Buckets are shared by hash collisions: keep only points of exactly this cell.
        if (cellX[j] !== fx || cellY[j] !== fy) continue;
        if (c === 0 && j <= i) continue;
        out[n++] = j;
      }
    }
    return n;
  }
}
