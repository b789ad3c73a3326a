import * as THREE from 'three';
import type { VehicleType } from '@cam/protocol';
import { newPose } from '../interpolation';
import type { AgentRecord, AgentStore } from '../store';
import { ownerColor, OWNER_COLORS, VEHICLE_TYPES, type FleetLike } from './fleet';
import { quadrotorGeometry, vtolGeometry } from './vehicleGeometry';

// The baseline the benchmark compares against: one Mesh (and one draw call) per agent, posed
// through Object3D position/rotation/scale. Same geometry, same interpolation, same on-screen
// minimum size; only the drawing strategy differs. Selected with ?fleet=naive.

const SIZE: Record<VehicleType, number> = { vtol: 11.5, quadrotor: 0.75 };

export class NaiveFleet implements FleetLike {
  readonly group = new THREE.Group();
  private readonly geometries: Record<VehicleType, THREE.BufferGeometry> = { vtol: vtolGeometry(), quadrotor: quadrotorGeometry() };
  private readonly meshes = new Map<string, THREE.Mesh<THREE.BufferGeometry, THREE.MeshLambertMaterial>>();
  private records: AgentRecord[] = [];
  private positions = new Float32Array(0);
  private membership = -1;
  private readonly pose = newPose();
  private readonly camPos = new THREE.Vector3();
  minPixels = 14;

  private index = new Map<string, number>();

  sync(store: AgentStore, membership: number): void {
    store.drainTouched(() => undefined); // every mesh is posed every frame anyway
    if (membership === this.membership) return;
    this.membership = membership;
    const byType: AgentRecord[][] = VEHICLE_TYPES.map(() => []);
    for (const r of store.all()) byType[VEHICLE_TYPES.indexOf(r.type)].push(r);
    this.records = byType.flat();
    this.index = new Map(this.records.map((r, i) => [r.id, i]));
    const live = new Set(this.records.map((r) => r.id));
    for (const [id, mesh] of this.meshes) {
      if (live.has(id)) continue;
      this.group.remove(mesh);
      mesh.material.dispose();
      this.meshes.delete(id);
    }
    for (const r of this.records) {
      if (this.meshes.has(r.id)) continue;
      const mesh = new THREE.Mesh(this.geometries[r.type], new THREE.MeshLambertMaterial({ vertexColors: true }));
      mesh.rotation.order = 'ZYX';
      this.meshes.set(r.id, mesh);
      this.group.add(mesh);
    }
    this.positions = new Float32Array(this.records.length * 3);
  }

  update(nowMs: number, camera: THREE.PerspectiveCamera, viewportHeight: number, selected: ReadonlySet<string>, hovered?: string): void {
    camera.getWorldPosition(this.camPos);
    const pxFactor = this.minPixels > 0 ? (this.minPixels * 2 * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2)) / Math.max(1, viewportHeight) : 0;
    const pose = this.pose;
    this.records.forEach((r, i) => {
      const mesh = this.meshes.get(r.id)!;
      if (!r.track.sample(nowMs, pose)) return;
      mesh.position.set(pose.p[0], pose.p[1], pose.p[2]);
      mesh.rotation.set(pose.a[0], -pose.a[1], pose.a[2]);
      const k = Math.max(1, (pxFactor * mesh.position.distanceTo(this.camPos)) / SIZE[r.type]);
      mesh.scale.setScalar(k);
      mesh.material.color.copy(selected.has(r.id) ? OWNER_COLORS.selected : hovered === r.id ? OWNER_COLORS.hovered : ownerColor(r));
      this.positions[i * 3] = pose.p[0];
      this.positions[i * 3 + 1] = pose.p[1];
      this.positions[i * 3 + 2] = pose.p[2];
    });
  }

  forEachDrawn(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    const p = this.positions;
    this.records.forEach((r, i) => fn(r, p[i * 3], p[i * 3 + 1], p[i * 3 + 2]));
  }

  forEachLive(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    this.forEachDrawn(fn);
  }

  positionOf(id: string, out: [number, number, number]): boolean {
    const i = this.index.get(id);
    if (i === undefined) return false;
    out[0] = this.positions[i * 3];
    out[1] = this.positions[i * 3 + 1];
    out[2] = this.positions[i * 3 + 2];
    return true;
  }

  drawnCount(): number {
    return this.records.length;
  }

  fullCount(): number {
    return this.liveCount(); // no level of detail: every agent has its full model
  }

  liveCount(): number {
    return this.records.length;
  }
}
