import * as THREE from 'three';

// The area an operator is drawing before announcing it: a dashed ring on the ground and a pin at
// its centre, so the circle is visible while the radius is dragged or typed.

const SEGMENTS = 96;

export class SarDraft {
  readonly group = new THREE.Group();
  private readonly ring: THREE.LineLoop;
  private readonly pin: THREE.Line;

  constructor() {
    this.group.name = 'sar-draft';
    const ringGeometry = new THREE.BufferGeometry();
    ringGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(SEGMENTS * 3), 3));
    this.ring = new THREE.LineLoop(ringGeometry, new THREE.LineDashedMaterial({ color: 0xffb020, dashSize: 12, gapSize: 8 }));
    const pinGeometry = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), new THREE.Vector3(0, 0, 80)]);
    this.pin = new THREE.Line(pinGeometry, new THREE.LineBasicMaterial({ color: 0xffb020 }));
    this.ring.frustumCulled = false;
    this.group.add(this.ring, this.pin);
    this.group.visible = false;
  }

  /** Shows the draft circle (ENU metres), or hides it with `undefined`. */
  set(center: [number, number] | undefined, radius: number): void {
    if (!center || !(radius > 0)) {
      this.group.visible = false;
      return;
    }
    const attr = this.ring.geometry.getAttribute('position') as THREE.BufferAttribute;
    for (let i = 0; i < SEGMENTS; i++) {
      const a = (i / SEGMENTS) * Math.PI * 2;
      attr.setXYZ(i, center[0] + radius * Math.cos(a), center[1] + radius * Math.sin(a), 2);
    }
    attr.needsUpdate = true;
    this.ring.computeLineDistances();
    this.pin.position.set(center[0], center[1], 0);
    this.group.visible = true;
  }
}
