import * as THREE from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import { BALLPARK } from './geography';

// Oracle Park as a landmark at the world origin: the field fanning out from home plate towards
// centre field, the stadium bowl around the infield, bleachers in left, the low right-field wall
// on McCovey Cove, and the big bottle behind left field. Proportions approximate the real park.

const QUARTER = Math.PI / 4;

/** Fence distance from home plate for an angle relative to centre field (left field positive). */
function fenceDistance(rel: number): number {
  const t = Math.min(1, Math.abs(rel) / QUARTER);
  const line = rel < 0 ? 94 : 103; // right field is short: the cove is right behind it
  return 122 + (line - 122) * t * t;
}

function fieldOutline(): THREE.Vector2[] {
  const [hx, hy] = BALLPARK.home;
  const cf = BALLPARK.centerFieldAngle;
  const points: THREE.Vector2[] = [];
  for (let i = 0; i <= 24; i++) {
    const rel = -QUARTER + (i / 24) * 2 * QUARTER;
    const r = fenceDistance(rel);
    points.push(new THREE.Vector2(hx + r * Math.cos(cf + rel), hy + r * Math.sin(cf + rel)));
  }
  // Foul territory behind home plate.
  for (let i = 1; i < 12; i++) {
    const a = cf + QUARTER + (i / 12) * (2 * Math.PI - 2 * QUARTER);
    points.push(new THREE.Vector2(hx + 22 * Math.cos(a), hy + 22 * Math.sin(a)));
  }
  return points;
}

function box(w: number, d: number, h: number, x: number, y: number, z: number, angle: number): THREE.BufferGeometry {
  const g = new THREE.BoxGeometry(w, d, h);
  g.rotateZ(angle);
  g.translate(x, y, z + h / 2);
  return g;
}

export function buildBallpark(): THREE.Group {
  const group = new THREE.Group();
  group.name = 'oracle-park';
  const [hx, hy] = BALLPARK.home;
  const cf = BALLPARK.centerFieldAngle;
  const outline = fieldOutline();

  const grass = new THREE.Mesh(new THREE.ShapeGeometry(new THREE.Shape(outline)), new THREE.MeshLambertMaterial({ color: 0x3f8f3a }));
  grass.position.z = 0.15;
  group.add(grass);

  // Infield dirt: a diamond with 27.4 m base paths, rotated so that second base points to centre field.
  const diamond = new THREE.Shape();
  const side = 27.4 * 1.25;
  // Home, first, second, third in order.
  const first = new THREE.Vector2(hx + side * Math.cos(cf - QUARTER), hy + side * Math.sin(cf - QUARTER));
  const second = new THREE.Vector2(hx + side * Math.SQRT2 * Math.cos(cf), hy + side * Math.SQRT2 * Math.sin(cf));
  const third = new THREE.Vector2(hx + side * Math.cos(cf + QUARTER), hy + side * Math.sin(cf + QUARTER));
  diamond.setFromPoints([new THREE.Vector2(hx, hy), first, second, third]);
  const dirt = new THREE.Mesh(new THREE.ShapeGeometry(diamond), new THREE.MeshLambertMaterial({ color: 0xa9774b }));
  dirt.position.z = 0.25;
  group.add(dirt);

  // Bowl: stepped tiers along every edge of the outline, by section.
  const lower: THREE.BufferGeometry[] = [];
  const upper: THREE.BufferGeometry[] = [];
  const brick: THREE.BufferGeometry[] = [];
  const cx = outline.reduce((s, p) => s + p.x, 0) / outline.length;
  const cy = outline.reduce((s, p) => s + p.y, 0) / outline.length;
  for (let i = 0; i < outline.length; i++) {
    const a = outline[i];
    const b = outline[(i + 1) % outline.length];
    const mx = (a.x + b.x) / 2;
    const my = (a.y + b.y) / 2;
    const len = a.distanceTo(b) + 1.5;
    const tangent = Math.atan2(b.y - a.y, b.x - a.x);
    let nx = Math.cos(tangent - Math.PI / 2);
    let ny = Math.sin(tangent - Math.PI / 2);
    if (nx * (mx - cx) + ny * (my - cy) < 0) {
      nx = -nx;
      ny = -ny;
    }
    let rel = Math.atan2(my - hy, mx - hx) - cf;
    rel = Math.atan2(Math.sin(rel), Math.cos(rel));
    const outfield = Math.abs(rel) < QUARTER - 0.02 && Math.hypot(mx - hx, my - hy) > 60;
    if (outfield && rel < -0.12) {
      brick.push(box(len, 3, 8, mx + nx * 2, my + ny * 2, 0, tangent)); // the right-field wall and arcade
    } else if (outfield) {
      lower.push(box(len, 22, 9, mx + nx * 12, my + ny * 12, 0, tangent)); // bleachers
    } else {
      lower.push(box(len, 26, 12, mx + nx * 14, my + ny * 14, 0, tangent));
      upper.push(box(len * 1.2, 18, 30, mx + nx * 34, my + ny * 34, 0, tangent));
    }
  }
  const add = (parts: THREE.BufferGeometry[], color: number) => {
    if (parts.length === 0) return;
    group.add(new THREE.Mesh(mergeGeometries(parts), new THREE.MeshLambertMaterial({ color })));
  };
  add(lower, 0x2f5645);
  add(upper, 0x8b4a3c);
  add(brick, 0x9a5544);

  // The bottle and the glove beyond the left-centre field bleachers.
  const lcf = cf + 0.55;
  const bx = hx + 150 * Math.cos(lcf);
  const by = hy + 150 * Math.sin(lcf);
  const bottle = new THREE.Mesh(new THREE.CylinderGeometry(4, 5, 24, 16).rotateX(Math.PI / 2).translate(bx, by, 12), new THREE.MeshLambertMaterial({ color: 0xb22222 }));
  const neck = new THREE.Mesh(new THREE.CylinderGeometry(1.5, 4, 8, 16).rotateX(Math.PI / 2).translate(bx, by, 28), new THREE.MeshLambertMaterial({ color: 0xb22222 }));
  const glove = new THREE.Mesh(new THREE.SphereGeometry(7, 16, 12).scale(1, 0.5, 1).translate(bx + 18, by - 6, 10), new THREE.MeshLambertMaterial({ color: 0x8b5a2b }));
  group.add(bottle, neck, glove);

  // Light towers on the upper deck.
  const poles: THREE.BufferGeometry[] = [];
  for (const rel of [QUARTER + 0.5, Math.PI, -QUARTER - 0.5, QUARTER + 1.4, -QUARTER - 1.4]) {
    const px = hx + 62 * Math.cos(cf + rel);
    const py = hy + 62 * Math.sin(cf + rel);
    poles.push(box(1.6, 1.6, 52, px, py, 0, 0), box(9, 2, 5, px, py, 50, cf + rel + Math.PI / 2));
  }
  add(poles, 0xd7d7d7);
  return group;
}
