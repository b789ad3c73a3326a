import * as THREE from 'three';

// DOM labels that follow agents on screen: the hovered and the selected ones only, so the
// overlay costs nothing when thousands fly.

export interface LabelSpec {
  id: string;
  text: string;
  x: number;
  y: number;
  z: number;
}

const v = new THREE.Vector3();

export class Labels {
  private readonly nodes = new Map<string, HTMLDivElement>();

  constructor(private readonly root: HTMLElement) {}

  update(specs: LabelSpec[], camera: THREE.Camera, width: number, height: number): void {
    const live = new Set<string>();
    for (const s of specs) {
      v.set(s.x, s.y, s.z).project(camera);
      if (v.z > 1 || v.z < -1) continue;
      live.add(s.id);
      let node = this.nodes.get(s.id);
      if (!node) {
        node = document.createElement('div');
        node.className = 'label';
        this.root.appendChild(node);
        this.nodes.set(s.id, node);
      }
      if (node.textContent !== s.text) node.textContent = s.text;
      const sx = ((v.x + 1) / 2) * width;
      const sy = ((1 - v.y) / 2) * height;
      node.style.transform = `translate(${sx.toFixed(1)}px, ${(sy - 18).toFixed(1)}px) translate(-50%, -100%)`;
    }
    for (const [id, node] of this.nodes) {
      if (!live.has(id)) {
        node.remove();
        this.nodes.delete(id);
      }
    }
  }
}
