// The canvas's CSS size, kept rather than read. Reading clientWidth or clientHeight in the
// render loop makes the browser restyle and lay out the page on the spot whenever the panels
// changed the DOM since the last frame (the agent list does, a few times a second); the size
// changes only on a resize, and a ResizeObserver reports that after layout, when reading it costs
// nothing.

export interface ViewSizeLike {
  /** CSS pixels. */
  readonly width: number;
  readonly height: number;
}

export class ViewSize implements ViewSizeLike {
  width: number;
  height: number;

  constructor(private readonly canvas: HTMLCanvasElement) {
    this.width = 0;
    this.height = 0;
    this.measure();
  }

  /** Reads the canvas's size now (the window's while it has none, e.g. not laid out yet); true when it changed. */
  measure(): boolean {
    const w = this.canvas.clientWidth || window.innerWidth;
    const h = this.canvas.clientHeight || window.innerHeight;
    if (w === this.width && h === this.height) return false;
    this.width = w;
    this.height = h;
    return true;
  }

  /** Calls `onResize` after each change of the canvas's box (and once when observing starts); returns a stop function. */
  observe(onResize: () => void): () => void {
    if (typeof ResizeObserver === 'undefined') return () => {};
    const observer = new ResizeObserver(() => onResize());
    observer.observe(this.canvas);
    return () => observer.disconnect();
  }
}
