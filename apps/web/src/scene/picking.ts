import * as THREE from 'three';
import type { FleetLike } from './fleet';

// Picking in screen space: the nearest drawn agent within a few pixels of the pointer. Cheaper
// than ray casts against thousands of instances and works however small a vehicle is drawn.

const v = new THREE.Vector3();

export function pickAgent(fleet: FleetLike, camera: THREE.Camera, px: number, py: number, width: number, height: number, radiusPx = 14): string | undefined {
  let best: string | undefined;
  let bestD = radiusPx * radiusPx;
  fleet.forEachDrawn((r, x, y, z) => {
    v.set(x, y, z).project(camera);
    if (v.z > 1 || v.z < -1) return; // behind the camera or past the far plane
    const sx = ((v.x + 1) / 2) * width;
    const sy = ((1 - v.y) / 2) * height;
    const d = (sx - px) ** 2 + (sy - py) ** 2;
    if (d < bestD) {
      bestD = d;
      best = r.id;
    }
  });
  return best;
}

const ray = new THREE.Raycaster();
const ground = new THREE.Plane(new THREE.Vector3(0, 0, 1), 0);
const ndc = new THREE.Vector2();

/** Where the pointer meets the ground (z = 0), in ENU metres. */
export function pickGround(camera: THREE.Camera, px: number, py: number, width: number, height: number): [number, number] | undefined {
  ndc.set((px / width) * 2 - 1, -(py / height) * 2 + 1);
  ray.setFromCamera(ndc, camera);
  const hit = ray.ray.intersectPlane(ground, new THREE.Vector3());
  return hit ? [hit.x, hit.y] : undefined;
}
