import * as THREE from 'three';
import type { VehicleType } from '@cam/protocol';
import { newPose, type Pose } from '../interpolation';
import type { AgentRecord } from '../store';
import { quadrotorGeometry, vtolGeometry } from './vehicleGeometry';

// Draws every agent: one InstancedMesh per vehicle type (one draw call each, whatever the count).
// Matrices are written straight into the instance buffer from the interpolated pose; colours are
// rewritten only for instances whose owner or selection changed.

export const VEHICLE_TYPES: readonly VehicleType[] = ['vtol', 'quadrotor'];

/** Characteristic size (m) of each type, used for the minimum on-screen size. */
const SIZE: Record<VehicleType, number> = { vtol: 11.5, quadrotor: 0.75 };

export const OWNER_COLORS = {
  own: new THREE.Color(0xff8a3d),
  tab: new THREE.Color(0x4da3ff),
  worker: new THREE.Color(0xb57cff),
  service: new THREE.Color(0x3ddc84),
  bridge: new THREE.Color(0x35d0d0),
  external: new THREE.Color(0x35d0d0),
  replay: new THREE.Color(0xc8c8c8),
  selected: new THREE.Color(0xffe14d),
  hovered: new THREE.Color(0xffffff),
} as const;

export function ownerColor(r: AgentRecord): THREE.Color {
  return r.owned ? OWNER_COLORS.own : OWNER_COLORS[r.ownerKind];
}

export interface FleetView {
  /** Ids drawn, in instance order, per type. */
  ids: string[];
  /** Drawn positions (x, y, z per instance), for picking, labels and trails. */
  positions: Float32Array;
  count: number;
}

class TypeLayer {
  mesh: THREE.InstancedMesh;
  records: AgentRecord[] = [];
  positions = new Float32Array(0);
  private colorKeys = new Int32Array(0);

  constructor(
    readonly type: VehicleType,
    private readonly geometry: THREE.BufferGeometry,
    private readonly material: THREE.Material,
    private readonly parent: THREE.Object3D,
  ) {
    this.mesh = this.create(256);
  }

  private create(capacity: number): THREE.InstancedMesh {
    const mesh = new THREE.InstancedMesh(this.geometry, this.material, capacity);
    mesh.name = `fleet-${this.type}`;
    mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    mesh.instanceColor = new THREE.InstancedBufferAttribute(new Float32Array(capacity * 3), 3);
    mesh.instanceColor.setUsage(THREE.DynamicDrawUsage);
    mesh.frustumCulled = false; // instances move; the mesh's bounding sphere would not follow them
    mesh.count = 0;
    this.parent.add(mesh);
    this.positions = new Float32Array(capacity * 3);
    this.colorKeys = new Int32Array(capacity).fill(-1);
    return mesh;
  }

  ensureCapacity(n: number): void {
    const capacity = this.mesh.instanceMatrix.count;
    if (n <= capacity) return;
    let next = capacity;
    while (next < n) next *= 2;
    this.parent.remove(this.mesh);
    this.mesh.dispose();
    this.mesh = this.create(next);
  }

  update(nowMs: number, camera: THREE.Vector3, pxFactor: number, selected: ReadonlySet<string>, hovered: string | undefined, pose: Pose): void {
    const n = this.records.length;
    this.ensureCapacity(n);
    const m = this.mesh.instanceMatrix.array as Float32Array;
    const colors = this.mesh.instanceColor!.array as Float32Array;
    const pos = this.positions;
    const size = SIZE[this.type];
    let colorsChanged = false;
    for (let i = 0; i < n; i++) {
      const r = this.records[i];
      if (!r.track.sample(nowMs, pose)) {
        const s = r.state;
        pose.p[0] = s.position[0];
        pose.p[1] = s.position[1];
        pose.p[2] = s.position[2];
        pose.a[0] = s.attitude[0];
        pose.a[1] = s.attitude[1];
        pose.a[2] = s.attitude[2];
      }
      const x = pose.p[0];
      const y = pose.p[1];
      const z = pose.p[2];
      pos[i * 3] = x;
      pos[i * 3 + 1] = y;
      pos[i * 3 + 2] = z;
      // Never smaller than a few pixels: scale up with distance past the true size.
      const dx = x - camera.x;
      const dy = y - camera.y;
      const dz = z - camera.z;
      const dist = Math.sqrt(dx * dx + dy * dy + dz * dz); // Math.hypot is several times slower
      const k = Math.max(1, (pxFactor * dist) / size);
      writeMatrix(m, i * 16, x, y, z, pose.a[0], pose.a[1], pose.a[2], k);
      const isSel = selected.has(r.id);
      const key = (r.version << 2) | (isSel ? 2 : 0) | (hovered === r.id ? 1 : 0);
      if (this.colorKeys[i] !== key) {
        this.colorKeys[i] = key;
        const c = isSel ? OWNER_COLORS.selected : hovered === r.id ? OWNER_COLORS.hovered : ownerColor(r);
        colors[i * 3] = c.r;
        colors[i * 3 + 1] = c.g;
        colors[i * 3 + 2] = c.b;
        colorsChanged = true;
      }
    }
    this.mesh.count = n;
    this.mesh.instanceMatrix.clearUpdateRanges();
    this.mesh.instanceMatrix.addUpdateRange(0, n * 16);
    this.mesh.instanceMatrix.needsUpdate = true;
    if (colorsChanged) this.mesh.instanceColor!.needsUpdate = true;
  }

  /** Forces colours to be rewritten (instance order changed). */
  resetColors(): void {
    this.colorKeys.fill(-1);
  }
}

/** Rotation Rz(yaw) * Ry(-pitch) * Rx(roll), uniform scale k, translation; column-major like three. */
function writeMatrix(te: Float32Array, o: number, x: number, y: number, z: number, roll: number, pitch: number, yaw: number, k: number): void {
  const cr = Math.cos(roll);
  const sr = Math.sin(roll);
  const cp = Math.cos(pitch);
  const sp = -Math.sin(pitch); // pitch > 0 is nose up: a negative rotation about the body's left (y) axis
  const cy = Math.cos(yaw);
  const sy = Math.sin(yaw);
  te[o] = cy * cp * k;
  te[o + 1] = sy * cp * k;
  te[o + 2] = -sp * k;
  te[o + 3] = 0;
  te[o + 4] = (cy * sp * sr - sy * cr) * k;
  te[o + 5] = (sy * sp * sr + cy * cr) * k;
  te[o + 6] = cp * sr * k;
  te[o + 7] = 0;
  te[o + 8] = (cy * sp * cr + sy * sr) * k;
  te[o + 9] = (sy * sp * cr - cy * sr) * k;
  te[o + 10] = cp * cr * k;
  te[o + 11] = 0;
  te[o + 12] = x;
  te[o + 13] = y;
  te[o + 14] = z;
  te[o + 15] = 1;
}

/** What the renderer needs of a fleet drawer (the instanced one, or the benchmark's naive one). */
export interface FleetLike {
  readonly group: THREE.Group;
  minPixels: number;
  sync(records: Iterable<AgentRecord>, membership: number): void;
  update(nowMs: number, camera: THREE.PerspectiveCamera, viewportHeight: number, selected: ReadonlySet<string>, hovered?: string): void;
  forEachDrawn(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void;
  drawnCount(): number;
}

export class Fleet implements FleetLike {
  readonly group = new THREE.Group();
  private readonly layers: Record<VehicleType, TypeLayer>;
  private readonly pose = newPose();
  private membership = -1;
  private readonly camPos = new THREE.Vector3();
  /** Minimum on-screen size of a vehicle in pixels; 0 draws true size. */
  minPixels = 14;

  constructor() {
    this.group.name = 'fleet';
    const material = new THREE.MeshLambertMaterial({ color: 0xffffff, vertexColors: true });
    this.layers = {
      vtol: new TypeLayer('vtol', vtolGeometry(), material, this.group),
      quadrotor: new TypeLayer('quadrotor', quadrotorGeometry(), material, this.group),
    };
  }

  /** Re-sorts agents into layers when the store's membership changed. */
  sync(records: Iterable<AgentRecord>, membership: number): void {
    if (membership === this.membership) return;
    this.membership = membership;
    for (const t of VEHICLE_TYPES) this.layers[t].records = [];
    for (const r of records) this.layers[r.type].records.push(r);
    for (const t of VEHICLE_TYPES) this.layers[t].resetColors();
  }

  update(nowMs: number, camera: THREE.PerspectiveCamera, viewportHeight: number, selected: ReadonlySet<string>, hovered?: string): void {
    camera.getWorldPosition(this.camPos);
    const pxFactor = this.minPixels > 0 ? (this.minPixels * 2 * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2)) / Math.max(1, viewportHeight) : 0;
    for (const t of VEHICLE_TYPES) this.layers[t].update(nowMs, this.camPos, pxFactor, selected, hovered, this.pose);
  }

  view(type: VehicleType): FleetView {
    const l = this.layers[type];
    return { ids: l.records.map((r) => r.id), positions: l.positions, count: l.records.length };
  }

  /** Iterates drawn agents with their drawn position. */
  forEachDrawn(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    for (const t of VEHICLE_TYPES) {
      const l = this.layers[t];
      const p = l.positions;
      for (let i = 0; i < l.records.length; i++) fn(l.records[i], p[i * 3], p[i * 3 + 1], p[i * 3 + 2]);
    }
  }

  drawnCount(): number {
    return this.layers.vtol.records.length + this.layers.quadrotor.records.length;
  }
}
