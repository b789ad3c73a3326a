import { signedDistance, shapeBounds, type Shape } from '../geometry/obstacles';

// Coverage bookkeeping: the area as a grid of small cells; a cell is searched once a unit's sensor footprint
// (a disc of radius swath/2 under the unit) has covered its centre.

export class CoverageGrid {
  readonly cell: number;
  private readonly x0: number;
  private readonly y0: number;
  private readonly nx: number;
  private readonly ny: number;
  /** 0 = outside the area, 1 = not yet searched, 2 = searched. */
  private readonly cells: Uint8Array;
  private readonly total: number;
  private done = 0;

  constructor(readonly shape: Shape, cell: number) {
    if (!(cell > 0)) throw new Error(`coverage grid: cell must be positive, got ${cell}`);
    const [minX, minY, maxX, maxY] = shapeBounds(shape);
    this.nx = Math.max(1, Math.ceil((maxX - minX) / cell));
    this.ny = Math.max(1, Math.ceil((maxY - minY) / cell));
    if (this.nx * this.ny > 4_000_000) throw new Error(`coverage grid: ${this.nx * this.ny} cells is too many; use a larger cell`);
    this.cell = cell;
    this.x0 = minX;
    this.y0 = minY;
    this.cells = new Uint8Array(this.nx * this.ny);
    let total = 0;
    for (let j = 0; j < this.ny; j++) {
      for (let i = 0; i < this.nx; i++) {
        const inside = signedDistance([minX + (i + 0.5) * cell, minY + (j + 0.5) * cell], shape) <= 0;
        if (inside) {
          this.cells[j * this.nx + i] = 1;
          total++;
        }
      }
    }
    this.total = total;
  }

  /** Marks every cell whose centre lies within `radius` of (x, y). Returns how many were newly searched. */
  mark(x: number, y: number, radius: number): number {
    const { cell, nx, ny } = this;
    const i0 = Math.max(0, Math.floor((x - radius - this.x0) / cell));
    const i1 = Math.min(nx - 1, Math.floor((x + radius - this.x0) / cell));
    const j0 = Math.max(0, Math.floor((y - radius - this.y0) / cell));
    const j1 = Math.min(ny - 1, Math.floor((y + radius - this.y0) / cell));
    const r2 = radius * radius;
    let fresh = 0;
    for (let j = j0; j <= j1; j++) {
      const cy = this.y0 + (j + 0.5) * cell - y;
      for (let i = i0; i <= i1; i++) {
        const k = j * nx + i;
        if (this.cells[k] !== 1) continue;
        const cx = this.x0 + (i + 0.5) * cell - x;
        if (cx * cx + cy * cy <= r2) {
          this.cells[k] = 2;
          fresh++;
        }
      }
    }
    this.done += fresh;
    return fresh;
  }

  /** Fraction of the area searched, 0..1. */
  fraction(): number {
    return this.total === 0 ? 1 : this.done / this.total;
  }
}
