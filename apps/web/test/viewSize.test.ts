import { afterEach, describe, expect, it, vi } from 'vitest';
import { ViewSize } from '../src/scene/viewSize';

// The canvas size the render loop reads: measured on a resize, read from the cache in between.

afterEach(() => {
  vi.unstubAllGlobals();
});

function canvas(width: number, height: number): HTMLCanvasElement & { reads: number; clientWidth: number; clientHeight: number } {
  const c = { reads: 0, w: width, h: height };
  return Object.defineProperties(c, {
    clientWidth: { get: () => (c.reads++, c.w), set: (v: number) => (c.w = v) },
    clientHeight: { get: () => (c.reads++, c.h), set: (v: number) => (c.h = v) },
  }) as unknown as HTMLCanvasElement & { reads: number; clientWidth: number; clientHeight: number };
}

describe('ViewSize', () => {
  it('holds the size from the last measure, without reading the canvas again', () => {
    vi.stubGlobal('window', { innerWidth: 1000, innerHeight: 700 });
    const c = canvas(800, 600);
    const size = new ViewSize(c);
    expect([size.width, size.height]).toEqual([800, 600]);
    const reads = c.reads;
    c.clientWidth = 640;
    expect([size.width, size.height]).toEqual([800, 600]);
    expect(c.reads).toBe(reads);
    expect(size.measure()).toBe(true);
    expect([size.width, size.height]).toEqual([640, 600]);
    expect(size.measure()).toBe(false);
  });

  it("takes the window's size while the canvas has none", () => {
    vi.stubGlobal('window', { innerWidth: 1000, innerHeight: 700 });
    const size = new ViewSize(canvas(0, 0));
    expect([size.width, size.height]).toEqual([1000, 700]);
  });

  it('calls back on each resize the observer reports, and stops when told', () => {
    vi.stubGlobal('window', { innerWidth: 1000, innerHeight: 700 });
    const observers: { cb: () => void; target?: unknown; off: boolean }[] = [];
    vi.stubGlobal(
      'ResizeObserver',
      class {
        private readonly o: { cb: () => void; target?: unknown; off: boolean };
        constructor(cb: () => void) {
          this.o = { cb, off: false };
          observers.push(this.o);
        }
        observe(t: unknown) {
          this.o.target = t;
        }
        disconnect() {
          this.o.off = true;
        }
      },
    );
    const c = canvas(800, 600);
    const size = new ViewSize(c);
    let calls = 0;
    const stop = size.observe(() => calls++);
    expect(observers).toHaveLength(1);
    expect(observers[0].target).toBe(c);
    observers[0].cb();
    expect(calls).toBe(1);
    stop();
    expect(observers[0].off).toBe(true);
  });
});
