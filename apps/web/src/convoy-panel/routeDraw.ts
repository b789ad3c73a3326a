import * as THREE from 'three';
import type { Vec3 } from '@cam/protocol';
import type { GroundTools } from '../cockpit/groundTool';

// Drawing a route on the map: each click adds a waypoint at the altitude the panel gives, the
// pointer drags a rubber band from the last one, double-click or Enter finishes, Esc cancels.
// The route being drawn is a dashed orange line with a marker on each waypoint.

const SAME_POINT_M = 2;

export class RouteDraw {
  readonly group = new THREE.Group();
  points: Vec3[] = [];
  private hover: [number, number] | undefined;
  private readonly material = new THREE.LineDashedMaterial({ color: 0xff8a3d, dashSize: 18, gapSize: 10, depthTest: false });
  private readonly markerMaterial = new THREE.MeshBasicMaterial({ color: 0xff8a3d, depthTest: false });
  private readonly markerGeometry = new THREE.SphereGeometry(7, 10, 6);
  private readonly listeners = new Set<() => void>();

  constructor(private readonly tools: GroundTools, private readonly altitude: () => number) {
    this.group.name = 'route-draft';
  }

  onChange(l: () => void): void {
    this.listeners.add(l);
  }

  private changed(): void {
    this.redraw();
    for (const l of this.listeners) l();
  }

  drawing(): boolean {
    return this.tools.current() === 'route';
  }

  /** Starts drawing; `done` gets the waypoints on finish (at least one). */
  start(done: (points: Vec3[]) => void, from?: Vec3): void {
    this.points = [];
    this.tools.start('route', {
      click: (p) => {
        const last = this.points[this.points.length - 1];
        if (last && Math.hypot(last[0] - p[0], last[1] - p[1]) < SAME_POINT_M) return; // the second click of a double-click
        this.points.push([p[0], p[1], this.altitude()]);
        this.changed();
      },
      move: (p) => {
        this.hover = p;
        this.redraw(from);
      },
      finish: () => {
        if (this.points.length === 0) return;
        const points = this.points;
        this.tools.release('route');
        this.hover = undefined;
        this.changed();
        done(points);
      },
      cancel: () => {
        this.points = [];
        this.hover = undefined;
        this.changed();
      },
    });
    this.from = from;
    this.changed();
  }

  private from: Vec3 | undefined;

  /** Clears the draft (after it was used). */
  clear(): void {
    this.points = [];
    this.changed();
  }

  private redraw(from = this.from): void {
    for (const c of [...this.group.children]) {
      this.group.remove(c);
      if (c instanceof THREE.Line) c.geometry.dispose();
    }
    const pts = [...(from ? [from] : []), ...this.points].map((p) => new THREE.Vector3(p[0], p[1], p[2]));
    if (this.hover && this.drawing()) pts.push(new THREE.Vector3(this.hover[0], this.hover[1], this.altitude()));
    if (pts.length >= 2) {
      const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), this.material);
      line.computeLineDistances();
      line.frustumCulled = false;
      line.renderOrder = 6;
      this.group.add(line);
    }
    for (const p of this.points) {
      const m = new THREE.Mesh(this.markerGeometry, this.markerMaterial);
      m.position.set(p[0], p[1], p[2]);
      m.renderOrder = 6;
      this.group.add(m);
    }
    this.group.updateMatrixWorld(true);
  }
}
