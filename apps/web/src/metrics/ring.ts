// A bounded time series: the newest `capacity` points, oldest dropped, for plots that run for hours.

export class RingSeries {
  private readonly xs: Float64Array;
  private readonly ys: Float64Array;
  private start = 0;
  private count = 0;

  constructor(readonly capacity: number) {
    if (!Number.isInteger(capacity) || capacity < 2) throw new Error(`RingSeries: capacity: must be an integer >= 2, got ${capacity}`);
    this.xs = new Float64Array(capacity);
    this.ys = new Float64Array(capacity);
  }

  get length(): number {
    return this.count;
  }

  push(x: number, y: number): void {
    const i = (this.start + this.count) % this.capacity;
    this.xs[i] = x;
    this.ys[i] = y;
    if (this.count < this.capacity) this.count++;
    else this.start = (this.start + 1) % this.capacity;
  }

  clear(): void {
    this.start = 0;
    this.count = 0;
  }

  /** Points with x <= `until` (all by default), oldest first, as uPlot's [xs, ys]. */
  arrays(until = Infinity): [number[], number[]] {
    const xs: number[] = [];
    const ys: number[] = [];
    for (let k = 0; k < this.count; k++) {
      const i = (this.start + k) % this.capacity;
      if (this.xs[i] > until) break;
      xs.push(this.xs[i]);
      ys.push(this.ys[i]);
    }
    return [xs, ys];
  }
}
