import * as THREE from 'three';
import type { Vec3 } from '@cam/protocol';

// The inspected agent's active waypoint command, drawn: a yellow line from the agent through its
// waypoints, with a small marker on each. Rebuilt only when the points change.

export class CommandPath {
  readonly group = new THREE.Group();
  private key = '';
  private readonly material = new THREE.LineBasicMaterial({ color: 0xffe14d, transparent: true, opacity: 0.95, depthTest: false });
  private readonly markerMaterial = new THREE.MeshBasicMaterial({ color: 0xffe14d, depthTest: false });
  private readonly markerGeometry = new THREE.OctahedronGeometry(6);
  private line: THREE.Line | undefined;
  private markers: THREE.Mesh[] = [];
  /** How many waypoints are drawn now. */
  count = 0;

  constructor() {
    this.group.name = 'inspected-command';
    this.group.renderOrder = 5;
  }

  set(from: Vec3 | undefined, waypoints: readonly Vec3[] | undefined): void {
    const key = waypoints ? waypoints.map((p) => p.join(',')).join(';') : '';
    if (key === this.key && this.line) {
      if (from) {
        const a = this.line.geometry.getAttribute('position') as THREE.BufferAttribute;
        a.setXYZ(0, from[0], from[1], from[2]);
        a.needsUpdate = true;
      }
      return;
    }
    this.key = key;
    this.clear();
    if (!waypoints || waypoints.length === 0) return;
    const points = [from ?? waypoints[0], ...waypoints].map((p) => new THREE.Vector3(p[0], p[1], p[2]));
    this.line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(points), this.material);
    this.line.frustumCulled = false;
    this.line.renderOrder = 5;
    this.group.add(this.line);
    for (const p of waypoints) {
      const m = new THREE.Mesh(this.markerGeometry, this.markerMaterial);
      m.position.set(p[0], p[1], p[2]);
      m.renderOrder = 5;
      this.markers.push(m);
      this.group.add(m);
    }
    this.count = waypoints.length;
    this.group.updateMatrixWorld(true);
  }

  private clear(): void {
    if (this.line) {
      this.group.remove(this.line);
      this.line.geometry.dispose();
      this.line = undefined;
    }
    for (const m of this.markers) this.group.remove(m);
    this.markers = [];
    this.count = 0;
  }
}
