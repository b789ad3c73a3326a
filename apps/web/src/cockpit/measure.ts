import * as THREE from 'three';
import type { GroundTools } from './groundTool';

// The distance tool: click two points on the ground; the line between them stays drawn with its
// horizontal length until the tool is used again or cancelled (Esc).

export class Measure {
  readonly group = new THREE.Group();
  private readonly material = new THREE.LineBasicMaterial({ color: 0xffffff, depthTest: false });
  private line: THREE.Line | undefined;
  private first: [number, number] | undefined;
  /** The last measurement: two ground points (ENU) and the distance between them, metres. */
  result: { a: [number, number]; b: [number, number]; metres: number } | undefined;
  private readonly listeners = new Set<() => void>();

  constructor(private readonly tools: GroundTools) {
    this.group.name = 'measure';
  }

  onChange(l: () => void): void {
    this.listeners.add(l);
  }

  private changed(): void {
    for (const l of this.listeners) l();
  }

  active(): boolean {
    return this.tools.current() === 'measure';
  }

  toggle(): void {
    if (this.active()) this.tools.stop();
    else this.start();
  }

  start(): void {
    this.first = undefined;
    this.tools.start('measure', {
      click: (p) => {
        if (!this.first) {
          this.first = p;
          this.draw(p, p);
          return;
        }
        this.set(this.first, p);
        this.first = undefined;
        this.tools.release('measure');
        this.changed();
      },
      move: (p) => {
        if (this.first && p) this.draw(this.first, p, false);
      },
      cancel: () => {
        this.first = undefined;
        this.clear();
        this.result = undefined;
        this.changed();
      },
    });
    this.changed();
  }

  /** Measures between two ground points (also the scripting entry). */
  set(a: [number, number], b: [number, number]): number {
    const metres = Math.hypot(b[0] - a[0], b[1] - a[1]);
    this.result = { a, b, metres };
    this.draw(a, b);
    this.changed();
    return metres;
  }

  private draw(a: [number, number], b: [number, number], keep = true): void {
    this.clear();
    const g = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(a[0], a[1], 2), new THREE.Vector3(b[0], b[1], 2)]);
    this.line = new THREE.Line(g, this.material);
    this.line.frustumCulled = false;
    this.line.renderOrder = 6;
    this.group.add(this.line);
    this.group.updateMatrixWorld(true);
    if (!keep) this.result = { a, b, metres: Math.hypot(b[0] - a[0], b[1] - a[1]) };
    if (!keep) this.changed();
  }

  private clear(): void {
    if (!this.line) return;
    this.group.remove(this.line);
    this.line.geometry.dispose();
    this.line = undefined;
  }
}
