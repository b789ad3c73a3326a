import * as THREE from 'three';
import type { ConflictAdvisory } from '@cam/protocol';
import { conflictColor, timeToConflict } from './advisories';

// One line per conflicting pair, between the two vehicles where they are drawn, coloured by the time
// to conflict (advisories.ts). One LineSegments with vertex colours, rewritten every frame.

export interface DrawnConflict {
  a: string;
  b: string;
  /** Seconds until the pair enters the protected zone (0: now). */
  tin: number;
  /** CSS colour of its line, '#rrggbb'. */
  color: string;
}

const MAX_LINES = 2_000;

export class ConflictLines {
  readonly lines: THREE.LineSegments;
  private readonly positions = new Float32Array(MAX_LINES * 6);
  private readonly colors = new Float32Array(MAX_LINES * 6);
  private readonly color = new THREE.Color();
  drawnList: DrawnConflict[] = [];

  constructor() {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(this.positions, 3).setUsage(THREE.DynamicDrawUsage));
    geometry.setAttribute('color', new THREE.BufferAttribute(this.colors, 3).setUsage(THREE.DynamicDrawUsage));
    geometry.setDrawRange(0, 0);
    this.lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.95, depthTest: false }));
    this.lines.name = 'conflict-lines';
    this.lines.frustumCulled = false;
    this.lines.renderOrder = 5;
  }

  /** Draws the advisory's pairs whose two vehicles are drawn (`positionOf`); none without an advisory. */
  update(advisory: ConflictAdvisory | undefined, positionOf: (id: string) => readonly number[] | undefined): void {
    const drawn: DrawnConflict[] = [];
    for (const c of advisory?.conflicts ?? []) {
      if (drawn.length >= MAX_LINES) break;
      const pa = positionOf(c.a);
      const pb = positionOf(c.b);
      if (!pa || !pb) continue;
      const o = drawn.length * 6;
      this.positions.set([pa[0], pa[1], pa[2], pb[0], pb[1], pb[2]], o);
      this.color.setHex(conflictColor(c));
      for (let k = 0; k < 2; k++) this.colors.set([this.color.r, this.color.g, this.color.b], o + 3 * k);
      drawn.push({ a: c.a, b: c.b, tin: timeToConflict(c), color: `#${this.color.getHexString()}` });
    }
    const geometry = this.lines.geometry;
    geometry.setDrawRange(0, drawn.length * 2);
    (geometry.attributes.position as THREE.BufferAttribute).needsUpdate = true;
    (geometry.attributes.color as THREE.BufferAttribute).needsUpdate = true;
    this.drawnList = drawn;
  }
}
