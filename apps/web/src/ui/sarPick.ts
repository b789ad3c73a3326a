import type * as THREE from 'three';
import { pickGround } from '../scene/picking';

// "SAR area" mode on the canvas: press on the ground to set the centre, drag to set the radius (a
// plain click keeps the typed radius). While armed, the pointer events are taken in the capture
// phase, before the camera controls and the selection see them, so the drag does not orbit.

const DRAG_SLOP_PX = 5;
const MIN_RADIUS_M = 10;

export interface SarPickHandlers {
  /** Centre set (ENU metres). */
  center(ground: [number, number]): void;
  /** Radius dragged out (metres). */
  radius(metres: number): void;
  /** The pick ended (a click or the end of a drag), or was cancelled (Esc). */
  done(cancelled: boolean): void;
}

export class SarPick {
  private armed = false;
  private press: { x: number; y: number; ground: [number, number]; dragging: boolean } | undefined;

  constructor(
    private readonly canvas: HTMLCanvasElement,
    private readonly camera: () => THREE.Camera,
    private readonly handlers: SarPickHandlers,
  ) {
    window.addEventListener('pointerdown', (e) => this.down(e), true);
    window.addEventListener('pointermove', (e) => this.move(e), true);
    window.addEventListener('pointerup', (e) => this.up(e), true);
    window.addEventListener(
      'keydown',
      (e) => {
        if (e.key !== 'Escape' || !this.armed) return;
        e.stopImmediatePropagation();
        this.disarm();
        this.handlers.done(true);
      },
      true,
    );
  }

  get isArmed(): boolean {
    return this.armed;
  }

  arm(): void {
    this.armed = true;
    this.canvas.dataset.armed = 'sar';
  }

  disarm(): void {
    this.armed = false;
    this.press = undefined;
    if (this.canvas.dataset.armed === 'sar') delete this.canvas.dataset.armed;
  }

  private local(e: PointerEvent): { x: number; y: number } {
    const r = this.canvas.getBoundingClientRect();
    return { x: e.clientX - r.left, y: e.clientY - r.top };
  }

  private ground(x: number, y: number): [number, number] | undefined {
    return pickGround(this.camera(), x, y, this.canvas.clientWidth, this.canvas.clientHeight);
  }

  private take(e: PointerEvent): void {
    e.stopPropagation();
    e.preventDefault();
  }

  private down(e: PointerEvent): void {
    if (!this.armed || e.target !== this.canvas || e.button !== 0) return;
    this.take(e);
    const { x, y } = this.local(e);
    const ground = this.ground(x, y);
    if (!ground) return; // the sky: stay armed
    this.press = { x, y, ground, dragging: false };
    this.handlers.center(ground);
  }

  private move(e: PointerEvent): void {
    const p = this.press;
    if (!this.armed || !p) return;
    this.take(e);
    const { x, y } = this.local(e);
    if (!p.dragging && Math.hypot(x - p.x, y - p.y) <= DRAG_SLOP_PX) return;
    p.dragging = true;
    const g = this.ground(x, y);
    if (g) this.handlers.radius(Math.max(MIN_RADIUS_M, Math.round(Math.hypot(g[0] - p.ground[0], g[1] - p.ground[1]))));
  }

  private up(e: PointerEvent): void {
    if (!this.armed || !this.press) return;
    this.take(e);
    this.disarm();
    this.handlers.done(false);
  }
}
