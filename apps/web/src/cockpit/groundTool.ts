import type { Renderer } from '../render';
import { pickGround } from '../scene/picking';

// One tool at a time may take the map's clicks (measuring a distance, drawing a convoy route):
// while it is active its clicks, double-clicks, Enter and Esc go to it, and selection leaves the
// clicks alone (Input checks the canvas's data-tool). The events still propagate: the orbit
// controls must see every pointerup, or they stay in a drag. A press that moves more than a few
// pixels is a drag (orbit), not a click.

export interface GroundToolHandlers {
  /** A click on the ground, ENU metres [east, north]. */
  click(p: [number, number]): void;
  /** Double-click or Enter. */
  finish?(): void;
  /** Esc, or another tool taking over. */
  cancel(): void;
  /** The pointer over the ground (undefined: off the ground). */
  move?(p: [number, number] | undefined): void;
}

const CLICK_SLOP_PX = 5;

export class GroundTools {
  private active: { name: string; h: GroundToolHandlers } | undefined;
  private down: { x: number; y: number } | undefined;
  private readonly listeners = new Set<(name: string | undefined) => void>();

  constructor(
    private readonly canvas: HTMLCanvasElement,
    private readonly renderer: Renderer,
  ) {
    canvas.addEventListener('pointerdown', (e) => {
      if (!this.active) return;
      this.down = { x: e.offsetX, y: e.offsetY };
    });
    canvas.addEventListener('pointerup', (e) => {
      if (!this.active) return;
      const d = this.down;
      this.down = undefined;
      if (!d || e.button !== 0 || Math.hypot(e.offsetX - d.x, e.offsetY - d.y) > CLICK_SLOP_PX) return;
      const p = this.ground(e.offsetX, e.offsetY);
      if (p) this.active.h.click(p);
    });
    canvas.addEventListener('dblclick', (e) => {
      if (!this.active?.h.finish) return;
      e.preventDefault();
      this.active.h.finish();
    });
    canvas.addEventListener('pointermove', (e) => this.active?.h.move?.(this.ground(e.offsetX, e.offsetY)));
    window.addEventListener('keydown', (e) => {
      if (!this.active) return;
      if (e.key === 'Escape') {
        e.stopImmediatePropagation();
        this.stop();
      } else if (e.key === 'Enter' && this.active.h.finish && !(e.target instanceof HTMLButtonElement)) {
        e.stopImmediatePropagation();
        e.preventDefault();
        this.active.h.finish();
      }
    }, { capture: true });
  }

  ground(x: number, y: number): [number, number] | undefined {
    return pickGround(this.renderer.stage.camera, x, y, this.canvas.clientWidth, this.canvas.clientHeight);
  }

  onChange(l: (name: string | undefined) => void): void {
    this.listeners.add(l);
  }

  /** Activates a tool; the one active before is cancelled. */
  start(name: string, h: GroundToolHandlers): void {
    this.stop();
    this.active = { name, h };
    this.canvas.dataset.tool = name;
    for (const l of this.listeners) l(name);
  }

  /** Ends the active tool (its cancel runs). */
  stop(): void {
    const a = this.active;
    if (!a) return;
    this.active = undefined;
    delete this.canvas.dataset.tool;
    a.h.cancel();
    for (const l of this.listeners) l(undefined);
  }

  /** Ends the active tool without cancelling it (it finished). */
  release(name: string): void {
    if (this.active?.name !== name) return;
    this.active = undefined;
    delete this.canvas.dataset.tool;
    for (const l of this.listeners) l(undefined);
  }

  current(): string | undefined {
    return this.active?.name;
  }
}
