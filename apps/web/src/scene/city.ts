import * as THREE from 'three';
import { BALLPARK, BRIDGE, ISLANDS, LAND, PIERS, isLand, type Pt } from './geography';
import { mulberry32 } from './rng';

// Ground, bay, piers and procedural city blocks. Buildings are one merged Mesh of boxes (one draw
// call for the whole city, built once: a software rasteriser runs an instanced draw as one draw per
// instance, which for 2,000 boxes cost more than their vertices); the layout is seeded so every tab
// sees the same city.

const CITY_SEED = 0x5f3759df;

function shapeOf(points: readonly Pt[]): THREE.Shape {
  return new THREE.Shape(points.map(([x, y]) => new THREE.Vector2(x, y)));
}

function flat(geometry: THREE.BufferGeometry, color: number, z: number): THREE.Mesh {
  const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color }));
  mesh.position.z = z;
  mesh.receiveShadow = false;
  mesh.matrixAutoUpdate = false;
  mesh.updateMatrix();
  return mesh;
}

export function buildTerrain(): THREE.Group {
  const group = new THREE.Group();
  group.name = 'terrain';

  const water = flat(new THREE.PlaneGeometry(40_000, 40_000), 0x2d5f7f, -1.5);
  water.name = 'bay';
  group.add(water);

  const land = flat(new THREE.ShapeGeometry(shapeOf(LAND)), 0xb9b4a6, 0);
  land.name = 'land';
  group.add(land);

  for (const pier of PIERS) {
    const geometry = new THREE.BoxGeometry(pier.size[0], pier.size[1], 2);
    const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color: 0x9d968a }));
    mesh.position.set(pier.center[0], pier.center[1], -0.6);
    mesh.rotation.z = pier.angle;
    group.add(mesh);
  }

  for (const island of ISLANDS) {
    const geometry = new THREE.SphereGeometry(island.radius, 32, 12, 0, Math.PI * 2, 0, Math.PI / 2);
    geometry.rotateX(Math.PI / 2);
    geometry.scale(1, 0.75, 0.22);
    const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color: 0x6f7f52 }));
    mesh.position.set(island.center[0], island.center[1], -2);
    group.add(mesh);
  }

  group.add(buildBridge());
  return group;
}

function buildBridge(): THREE.Group {
  const group = new THREE.Group();
  group.name = 'bay-bridge';
  const [x0, y0] = BRIDGE.from;
  const [x1, y1] = BRIDGE.to;
  const length = Math.hypot(x1 - x0, y1 - y0);
  const angle = Math.atan2(y1 - y0, x1 - x0);
  const grey = new THREE.MeshLambertMaterial({ color: 0x8a9099 });
  const deck = new THREE.Mesh(new THREE.BoxGeometry(length, 22, 3), grey);
  deck.position.set((x0 + x1) / 2, (y0 + y1) / 2, 58);
  deck.rotation.z = angle;
  group.add(deck);
  // Suspension towers at roughly a quarter and three quarters of the span.
  for (const f of [0.12, 0.38, 0.62, 0.88]) {
    const tower = new THREE.Mesh(new THREE.BoxGeometry(8, 26, 160), grey);
    tower.position.set(x0 + (x1 - x0) * f, y0 + (y1 - y0) * f, 80);
    tower.rotation.z = angle;
    group.add(tower);
  }
  return group;
}

type Box = { x: number; y: number; w: number; d: number; h: number; angle: number; color: THREE.Color };

/** Rectangle corners of a block centred at (cx, cy), rotated by `angle`. */
function corners(cx: number, cy: number, w: number, d: number, angle: number): Pt[] {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  return [
    [-w / 2, -d / 2],
    [w / 2, -d / 2],
    [w / 2, d / 2],
    [-w / 2, d / 2],
  ].map(([u, v]) => [cx + u * c - v * s, cy + u * s + v * c] as Pt);
}

function nearBallpark(x: number, y: number): boolean {
  const [hx, hy] = BALLPARK.home;
  return Math.hypot(x - hx - 50, y - hy + 30) < 190;
}

/** Taller towers around Rincon Hill and the Financial District, mid-rise elsewhere. */
function heightAt(x: number, y: number, rnd: () => number): number {
  const downtown = Math.exp(-(((x + 450) / 700) ** 2 + ((y - 1350) / 650) ** 2));
  const rincon = Math.exp(-(((x + 100) / 300) ** 2 + ((y - 800) / 300) ** 2));
  const base = 12 + rnd() * 22;
  const tower = rnd() < 0.35 ? (downtown * 170 + rincon * 120) * (0.4 + rnd()) : 0;
  return base + tower;
}

function layoutBlocks(): Box[] {
  const rnd = mulberry32(CITY_SEED);
  const boxes: Box[] = [];
  const grids = [
    // South of Market: the grid runs at 45 degrees, long blocks.
    { angle: Math.PI / 4, blockW: 250, blockD: 165, street: 26, ox: 0, oy: 0, extent: 3200, keep: (_x: number, y: number) => y > -160 || _x < -900 },
    // Mission Bay, south of the creek: a north-aligned grid of smaller blocks.
    { angle: 0.02, blockW: 150, blockD: 120, street: 24, ox: 40, oy: -300, extent: 2600, keep: (x: number, y: number) => y < -260 && x > -2000 },
  ];
  for (const grid of grids) {
    const c = Math.cos(grid.angle);
    const s = Math.sin(grid.angle);
    const stepU = grid.blockW + grid.street;
    const stepV = grid.blockD + grid.street;
    const n = Math.ceil(grid.extent / Math.min(stepU, stepV));
    for (let i = -n; i <= n; i++) {
      for (let j = -n; j <= n; j++) {
        const u = i * stepU;
        const v = j * stepV;
        const cx = grid.ox + u * c - v * s;
        const cy = grid.oy + u * s + v * c;
        if (Math.hypot(cx, cy) > grid.extent || !grid.keep(cx, cy) || nearBallpark(cx, cy)) continue;
        if (!corners(cx, cy, grid.blockW + 30, grid.blockD + 30, grid.angle).every(([x, y]) => isLand(x, y))) continue;
        // Sidewalk plate, then a few buildings filling the block.
        boxes.push({ x: cx, y: cy, w: grid.blockW, d: grid.blockD, h: 0.4, angle: grid.angle, color: new THREE.Color(0xd3cfc4) });
        const split = 2 + Math.floor(rnd() * 2);
        const partW = grid.blockW / split;
        for (let k = 0; k < split; k++) {
          for (const side of [-1, 1]) {
            if (rnd() < 0.12) continue; // a lot or a small park
            const w = partW * (0.7 + rnd() * 0.25);
            const d = (grid.blockD / 2) * (0.7 + rnd() * 0.25);
            const lu = -grid.blockW / 2 + partW * (k + 0.5);
            const lv = (side * grid.blockD) / 4;
            const bx = cx + lu * c - lv * s;
            const by = cy + lu * s + lv * c;
            const shade = 0.62 + rnd() * 0.3;
            const tint = rnd();
            const color = new THREE.Color(shade * (tint < 0.3 ? 1.0 : 0.95), shade * 0.96, shade * (tint > 0.7 ? 1.02 : 0.9));
            boxes.push({ x: bx, y: by, w, d, h: heightAt(bx, by, rnd), angle: grid.angle, color });
          }
        }
      }
    }
  }
  return boxes;
}

export function buildCity(): THREE.Mesh {
  const boxes = layoutBlocks();
  const unit = new THREE.BoxGeometry(1, 1, 1).translate(0, 0, 0.5); // boxes stand on the ground
  const up = unit.getAttribute('position');
  const un = unit.getAttribute('normal');
  const ui = unit.index!;
  const n = up.count;
  const position = new Float32Array(boxes.length * n * 3);
  const normal = new Float32Array(boxes.length * n * 3);
  const color = new Float32Array(boxes.length * n * 3);
  const index = new Uint32Array(boxes.length * ui.count);
  boxes.forEach((b, i) => {
    const c = Math.cos(b.angle);
    const s = Math.sin(b.angle);
    for (let v = 0; v < n; v++) {
      const o = (i * n + v) * 3;
      const x = up.getX(v) * b.w;
      const y = up.getY(v) * b.d;
      position[o] = b.x + x * c - y * s;
      position[o + 1] = b.y + x * s + y * c;
      position[o + 2] = up.getZ(v) * b.h;
      // Scaling along the box's own axes keeps its face normals; only the rotation turns them.
      normal[o] = un.getX(v) * c - un.getY(v) * s;
      normal[o + 1] = un.getX(v) * s + un.getY(v) * c;
      normal[o + 2] = un.getZ(v);
      color[o] = b.color.r;
      color[o + 1] = b.color.g;
      color[o + 2] = b.color.b;
    }
    for (let k = 0; k < ui.count; k++) index[i * ui.count + k] = i * n + ui.getX(k);
  });
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(position, 3));
  geometry.setAttribute('normal', new THREE.BufferAttribute(normal, 3));
  geometry.setAttribute('color', new THREE.BufferAttribute(color, 3));
  geometry.setIndex(new THREE.BufferAttribute(index, 1));
  geometry.computeBoundingSphere();
  const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color: 0xffffff, vertexColors: true }));
  mesh.name = 'city';
  return mesh;
}
