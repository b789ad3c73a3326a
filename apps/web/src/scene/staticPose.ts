import type * as THREE from 'three';

// When is the camera "still"? OrbitControls' damping never stops exactly: the camera creeps by
// ever smaller amounts for thousands of frames. So a pose is compared by how far it moves the
// picture, in drawing-buffer pixels, not by exact equality of its matrices:
//   shift = focal * (rotation + translation / REFERENCE_DEPTH_M)
// focal the vertical focal length in pixels (projection[5] * height / 2), rotation the largest
// change of an element of the camera's axes (about the angle, in radians, for small turns) and
// translation the camera's move in metres, seen at the depth of the nearest things one usually
// looks at (the orbit's minimum distance): a worst case, several times the motion at the orbit's target. A change of projection or of the buffer's size is always
// a new pose (those do not creep).

/** Depth (m) at which a camera translation is converted to pixels. */
export const REFERENCE_DEPTH_M = 20;

/** A camera pose: world matrix, projection matrix and drawing-buffer size, copied. */
export class CameraPose {
  readonly world = new Float64Array(16);
  readonly projection = new Float64Array(16);
  width = 0;
  height = 0;
  /** False until the first capture. */
  valid = false;

  capture(camera: THREE.Camera, width: number, height: number): void {
    this.world.set(camera.matrixWorld.elements);
    this.projection.set(camera.projectionMatrix.elements);
    this.width = width;
    this.height = height;
    this.valid = true;
  }

  copy(other: CameraPose): void {
    this.world.set(other.world);
    this.projection.set(other.projection);
    this.width = other.width;
    this.height = other.height;
    this.valid = other.valid;
  }

  /** How many pixels the picture moves from this pose to the camera's; Infinity for another projection or size. */
  shiftTo(camera: THREE.Camera, width: number, height: number): number {
    if (!this.valid || width !== this.width || height !== this.height) return Infinity;
    const p = camera.projectionMatrix.elements;
    for (let i = 0; i < 16; i++) {
      if (Math.abs(p[i] - this.projection[i]) > 1e-9 * Math.max(1, Math.abs(p[i]))) return Infinity;
    }
    const m = camera.matrixWorld.elements;
    let rotation = 0;
    for (const i of [0, 1, 2, 4, 5, 6, 8, 9, 10]) rotation = Math.max(rotation, Math.abs(m[i] - this.world[i]));
    const translation = Math.hypot(m[12] - this.world[12], m[13] - this.world[13], m[14] - this.world[14]);
    const focal = (Math.abs(p[5]) * height) / 2;
    return focal * (rotation + translation / REFERENCE_DEPTH_M);
  }
}
