import * as THREE from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';

// One merged BufferGeometry per vehicle type, so each type is drawn by a single InstancedMesh.
// Body frame: x forward (yaw 0 faces east), y left, z up; metres at true size. Parts carry
// vertex colours; light parts take the per-instance tint (owner, selection), dark parts stay dark.

const LIGHT = new THREE.Color(0xf2f2f2);
const DARK = new THREE.Color(0x2a2d33);
const GLASS = new THREE.Color(0x4a6f8f);

function part(geometry: THREE.BufferGeometry, color: THREE.Color): THREE.BufferGeometry {
  const g = geometry.index ? geometry.toNonIndexed() : geometry;
  g.deleteAttribute('uv');
  const n = g.getAttribute('position').count;
  const colors = new Float32Array(n * 3);
  for (let i = 0; i < n; i++) color.toArray(colors, i * 3);
  g.setAttribute('color', new THREE.BufferAttribute(colors, 3));
  return g;
}

/** A flat rotor disc lying in the body's xy plane. */
function rotor(radius: number, x: number, y: number, z: number): THREE.BufferGeometry {
  return new THREE.CylinderGeometry(radius, radius, radius * 0.06, 10, 1, false).rotateX(Math.PI / 2).translate(x, y, z);
}

/** VTOL air taxi: a 7 m fuselage, an 11 m wing with four tilt rotors, a V-tail with two more. */
export function vtolGeometry(): THREE.BufferGeometry {
  const parts = [
    part(new THREE.CapsuleGeometry(0.85, 5.2, 2, 8).rotateZ(Math.PI / 2).scale(1, 1, 0.9), LIGHT),
    part(new THREE.SphereGeometry(0.75, 8, 4).scale(1.3, 0.9, 0.6).translate(2.3, 0, 0.45), GLASS),
    part(new THREE.BoxGeometry(1.5, 11.5, 0.18).translate(0.4, 0, 0.55), LIGHT),
    part(new THREE.BoxGeometry(0.9, 3.6, 0.12).rotateX(0.55).translate(-3.3, 1.3, 0.9), LIGHT),
    part(new THREE.BoxGeometry(0.9, 3.6, 0.12).rotateX(-0.55).translate(-3.3, -1.3, 0.9), LIGHT),
  ];
  for (const y of [-5.2, -2.7, 2.7, 5.2]) {
    parts.push(part(new THREE.CylinderGeometry(0.22, 0.22, 1.4, 5, 1, true).rotateZ(Math.PI / 2).translate(1.1, y, 0.55), DARK));
    parts.push(part(rotor(1.25, 1.8, y, 0.75), DARK));
  }
  for (const y of [-2.4, 2.4]) parts.push(part(rotor(1.0, -3.6, y, 1.55), DARK));
  return mergeGeometries(parts);
}

/** Quadrotor: a 0.7 m X frame, four 0.25 m rotors, a body with a nose marker. */
export function quadrotorGeometry(): THREE.BufferGeometry {
  const parts = [part(new THREE.BoxGeometry(0.3, 0.22, 0.12), LIGHT), part(new THREE.BoxGeometry(0.08, 0.1, 0.06).translate(0.18, 0, 0.02), GLASS)];
  for (const a of [Math.PI / 4, (3 * Math.PI) / 4, (5 * Math.PI) / 4, (7 * Math.PI) / 4]) {
    const x = Math.cos(a) * 0.35;
    const y = Math.sin(a) * 0.35;
    parts.push(part(new THREE.BoxGeometry(0.7, 0.04, 0.03).rotateZ(a).translate(x / 2, y / 2, 0), LIGHT));
    parts.push(part(new THREE.CylinderGeometry(0.02, 0.02, 0.08, 4, 1, true).rotateX(Math.PI / 2).translate(x, y, 0.05), DARK));
    parts.push(part(rotor(0.2, x, y, 0.09), DARK));
  }
  return mergeGeometries(parts);
}

/**
 * A tetrahedron spanning `x` x `y` x `z` metres: a ridge along x (its two ends on the axis) under a
 * cross edge along y at the top, centred, indexed (the material shades it flat from screen-space
 * derivatives). Seen from above it is an x by y rhombus, from the side and the front a triangle
 * (never a sliver: no view of a tetrahedron is degenerate), in 4 vertices and 4 faces where the
 * octahedron it replaced had 6 and 8: a rasteriser on the CPU pays per vertex and per face even for a
 * model a few pixels large. Faces are wound outwards.
 */
export function tetrahedron(x: number, y: number, z: number): THREE.BufferGeometry {
  const g = new THREE.BufferGeometry();
  const [a, b, h] = [x / 2, y / 2, z / 2];
  const p = [a, 0, -h, -a, 0, -h, 0, b, h, 0, -b, h];
  g.setAttribute('position', new THREE.Float32BufferAttribute(p, 3));
  const faces = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
  const v = (i: number) => new THREE.Vector3(p[i * 3], p[i * 3 + 1], p[i * 3 + 2]);
  const index: number[] = [];
  for (const [i, j, k] of faces) {
    // The vertex not in this face is inside its back: the normal must point away from it.
    const other = v(6 - i - j - k);
    const normal = v(j).sub(v(i)).cross(v(k).sub(v(i)));
    index.push(...(normal.dot(other.sub(v(i))) < 0 ? [i, j, k] : [i, k, j]));
  }
  g.setIndex(index);
  g.computeVertexNormals();
  return g;
}

// Far models: what a vehicle a few pixels large still shows (its outline and heading) in 8 shared
// vertices instead of about a thousand. No vertex colours: the instance colour tints the whole model.

/** VTOL far model: the fuselage and the wing, each a tetrahedron (8 vertices, 8 faces). */
export function vtolFarGeometry(): THREE.BufferGeometry {
  return mergeGeometries([tetrahedron(7, 1.7, 1.5), tetrahedron(1.6, 11.5, 0.3).translate(0.4, 0, 0.55)]);
}

/** Quadrotor far model: the X frame as two crossed flat tetrahedra (8 vertices, 8 faces). */
export function quadrotorFarGeometry(): THREE.BufferGeometry {
  return mergeGeometries([tetrahedron(0.75, 0.14, 0.1).rotateZ(Math.PI / 4), tetrahedron(0.75, 0.14, 0.1).rotateZ(-Math.PI / 4)]);
}
