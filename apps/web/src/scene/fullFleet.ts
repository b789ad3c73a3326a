import * as THREE from 'three';
import type { VehicleType } from '@cam/protocol';
import { newPose, type Pose } from '../interpolation';
import type { AgentRecord, AgentStore } from '../store';
import { OWNER_COLORS, ownerColor, SIZE, VEHICLE_TYPES, writeMatrix, type FleetLike } from './fleet';
import { quadrotorGeometry, vtolGeometry } from './vehicleGeometry';

// The instanced fleet as it was before it tracked what changed, kept as the benchmark's baseline
// (?fleet=full): every frame it samples every agent it knows and rewrites its whole instance
// buffer, with the minimum on-screen size folded into each matrix. Same geometry, interpolation
// and colours as Fleet; only the per-frame work differs.

class FullLayer {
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
    mesh.frustumCulled = false;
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
      const dx = x - camera.x;
      const dy = y - camera.y;
      const dz = z - camera.z;
      const dist = Math.sqrt(dx * dx + dy * dy + dz * dz);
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

  resetColors(): void {
    this.colorKeys.fill(-1);
  }
}

export class FullFleet implements FleetLike {
  readonly group = new THREE.Group();
  private readonly layers: Record<VehicleType, FullLayer>;
  private readonly pose = newPose();
  private membership = -1;
  private readonly camPos = new THREE.Vector3();
  private index = new Map<string, [FullLayer, number]>();
  minPixels = 14;

  constructor() {
    this.group.name = 'fleet';
    const material = new THREE.MeshLambertMaterial({ color: 0xffffff, vertexColors: true });
    this.layers = {
      vtol: new FullLayer('vtol', vtolGeometry(), material, this.group),
      quadrotor: new FullLayer('quadrotor', quadrotorGeometry(), material, this.group),
    };
  }

  sync(store: AgentStore, membership: number): void {
    store.drainTouched(() => undefined); // everything is rewritten every frame anyway
    if (membership === this.membership) return;
    this.membership = membership;
    for (const t of VEHICLE_TYPES) this.layers[t].records = [];
    for (const r of store.all()) this.layers[r.type].records.push(r);
    this.index = new Map();
    for (const t of VEHICLE_TYPES) {
      this.layers[t].resetColors();
      this.layers[t].records.forEach((r, i) => this.index.set(r.id, [this.layers[t], i]));
    }
  }

  update(nowMs: number, camera: THREE.PerspectiveCamera, viewportHeight: number, selected: ReadonlySet<string>, hovered?: string): void {
    camera.getWorldPosition(this.camPos);
    const pxFactor = this.minPixels > 0 ? (this.minPixels * 2 * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2)) / Math.max(1, viewportHeight) : 0;
    for (const t of VEHICLE_TYPES) this.layers[t].update(nowMs, this.camPos, pxFactor, selected, hovered, this.pose);
  }

  forEachDrawn(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    for (const t of VEHICLE_TYPES) {
      const l = this.layers[t];
      const p = l.positions;
      for (let i = 0; i < l.records.length; i++) fn(l.records[i], p[i * 3], p[i * 3 + 1], p[i * 3 + 2]);
    }
  }

  /** Every agent counts as live here: trails follow all of them, as they did. */
  forEachLive(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    this.forEachDrawn(fn);
  }

  positionOf(id: string, out: [number, number, number]): boolean {
    const at = this.index.get(id);
    if (!at) return false;
    const p = at[0].positions;
    out[0] = p[at[1] * 3];
    out[1] = p[at[1] * 3 + 1];
    out[2] = p[at[1] * 3 + 2];
    return true;
  }

  drawnCount(): number {
    return this.layers.vtol.records.length + this.layers.quadrotor.records.length;
  }

  fullCount(): number {
    return this.liveCount(); // no level of detail: every agent has its full model
  }

  liveCount(): number {
    return this.drawnCount();
  }
}
