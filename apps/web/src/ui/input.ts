import type { VehicleType } from '@cam/protocol';
import type { Renderer } from '../render';
import { pickAgent, pickGround } from '../scene/picking';

// Pointer input on the canvas: hover, click-to-select (shift adds), and two armed actions that
// take the next click on the ground: "fly here" for the selection and "spawn here".

export type GroundAction = { kind: 'flyto' } | { kind: 'spawn'; type: VehicleType; count: number };

export interface InputHandlers {
  flyTo(ids: string[], ground: [number, number]): void;
  spawnAt(type: VehicleType, count: number, ground: [number, number]): void;
  selectionChanged(): void;
}

const CLICK_SLOP_PX = 5;

export class Input {
  armed: GroundAction | undefined;
  private down: { x: number; y: number } | undefined;
  private pointer: { x: number; y: number } | undefined;
  handlers: InputHandlers | undefined;

  constructor(
    private readonly canvas: HTMLCanvasElement,
    private readonly renderer: Renderer,
  ) {
    canvas.addEventListener('pointerdown', (e) => (this.down = { x: e.offsetX, y: e.offsetY }));
    canvas.addEventListener('pointerup', (e) => {
      const d = this.down;
      this.down = undefined;
      if (this.canvas.dataset.tool) return; // a cockpit tool (measure, route drawing) takes the clicks
      if (!d || Math.hypot(e.offsetX - d.x, e.offsetY - d.y) > CLICK_SLOP_PX || e.button !== 0) return;
      this.click(e.offsetX, e.offsetY, e.shiftKey);
    });
    canvas.addEventListener('pointermove', (e) => (this.pointer = { x: e.offsetX, y: e.offsetY }));
    canvas.addEventListener('pointerleave', () => {
      this.pointer = undefined;
      this.renderer.hovered = undefined;
    });
    window.addEventListener('keydown', (e) => {
      if (e.key !== 'Escape') return;
      if (this.armed) this.disarm();
      else {
        this.renderer.selected.clear();
        this.handlers?.selectionChanged();
      }
    });
    // Hover picking once per frame at most.
    const hover = () => {
      if (this.pointer && !this.down) {
        const { width, height } = this.renderer.stage.size; // every frame: the cached size, not the layout
        this.renderer.hovered = pickAgent(this.renderer.fleet, this.renderer.stage.camera, this.pointer.x, this.pointer.y, width, height);
      }
      requestAnimationFrame(hover);
    };
    requestAnimationFrame(hover);
  }

  armFlyTo(): void {
    this.armed = { kind: 'flyto' };
    this.canvas.dataset.armed = 'flyto';
  }

  armSpawn(type: VehicleType, count: number): void {
    this.armed = { kind: 'spawn', type, count };
    this.canvas.dataset.armed = 'spawn';
  }

  disarm(): void {
    this.armed = undefined;
    delete this.canvas.dataset.armed;
  }

  select(id: string, add: boolean): void {
    const sel = this.renderer.selected;
    if (!add) sel.clear();
    if (add && sel.has(id)) sel.delete(id);
    else sel.add(id);
    this.handlers?.selectionChanged();
  }

  private click(x: number, y: number, shift: boolean): void {
    const { width, height } = this.renderer.stage.size; // as hover picking sees it
    const camera = this.renderer.stage.camera;
    const armed = this.armed;
    if (armed) {
      const ground = pickGround(camera, x, y, width, height);
      if (!ground) return; // clicked the sky: stay armed
      this.disarm();
      if (armed.kind === 'flyto') this.handlers?.flyTo([...this.renderer.selected], ground);
      else this.handlers?.spawnAt(armed.type, armed.count, ground);
      return;
    }
    const id = pickAgent(this.renderer.fleet, camera, x, y, width, height);
    if (id) this.select(id, shift);
    else if (!shift) {
      this.renderer.selected.clear();
      this.handlers?.selectionChanged();
    }
  }
}
