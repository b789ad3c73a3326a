import * as THREE from 'three';
import type { VehicleType } from '@cam/protocol';
import type { Track } from '../interpolation';
import type { AgentRecord } from '../store';

// Where the fleet's instances live on the GPU. Two kinds of layer with one interface:
// - InstancedLayer: one InstancedMesh (a matrix and a colour per instance) for the full models;
// - MergedLayer: one plain Mesh whose buffers hold every agent's few vertices, written on the CPU
//   when its pose changes, for the far models and the stale markers. A software rasteriser
//   (SwiftShader) runs an instanced draw as one internal draw per instance, about 25-40 µs each
//   however small the model (measured here: 7,000 six-vertex markers cost 150-240 ms a frame), while
//   a merged mesh is one draw whatever the count; its 4 or 8 vertices per agent cost little to
//   write. The minimum on-screen size is applied in both vertex shaders around each agent's centre.
// Both keep each agent's matrix (rotation and position, unit scale) and colour on the CPU, so an
// agent moves between any two layers as drawn, and both fill a hole with their last instance.

export type Detail = 'full' | 'far' | 'stale';

export interface Slot {
  record: AgentRecord;
  layer: Layer;
  /** Instance index in its layer. */
  index: number;
  /** In a live layer, full or far (false: the stale one). */
  live: boolean;
  /** The update that last visited it (an instance moved to a layer not yet visited is not visited twice). */
  visited: number;
  /** The track and its revision last drawn: a new state or a replaced track forces a sample. */
  track: Track | undefined;
  revision: number;
  /** The drawn pose stays as it is until the next state (see Track.settled). */
  settled: boolean;
  colorKey: number;
  /** Membership pass that last saw the record. */
  seen: number;
}

/** Rotation Rz(yaw) * Ry(-pitch) * Rx(roll), uniform scale k, translation; column-major like three. */
export function writeMatrix(te: Float32Array, o: number, x: number, y: number, z: number, roll: number, pitch: number, yaw: number, k: number): void {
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

/** Extends an attribute's pending upload range (kept until the renderer uploads and clears it) by items [first, last]. */
export function markUpload(attr: THREE.BufferAttribute, first: number, last: number): void {
  if (last < first) return;
  const size = attr.itemSize;
  let start = first * size;
  let end = (last + 1) * size;
  const pending = attr.updateRanges[0];
  if (pending) {
    start = Math.min(start, pending.start);
    end = Math.max(end, pending.start + pending.count);
  }
  attr.clearUpdateRanges();
  attr.addUpdateRange(start, end - start);
  attr.needsUpdate = true;
}

/** The agents of one vehicle type at one detail, with their drawn matrices, colours and positions. */
export abstract class Layer {
  abstract readonly mesh: THREE.Mesh;
  readonly slots: Slot[] = [];
  readonly live: boolean;
  positions = new Float32Array(256 * 3);
  protected first = Infinity;
  protected last = -1;
  protected colFirst = Infinity;
  protected colLast = -1;

  constructor(
    readonly type: VehicleType,
    readonly detail: Detail,
  ) {
    this.live = detail !== 'stale';
  }

  /** The CPU copy of every instance's matrix (16 floats) and colour (3). */
  abstract matrices(): Float32Array;
  abstract colors(): Float32Array;
  /** Room for at least n instances, keeping what is drawn. */
  protected abstract grow(n: number): void;
  protected abstract capacity(): number;
  /** Writes instance i's GPU data from its matrix (pose) or its colour. */
  protected abstract emitPose(i: number): void;
  protected abstract emitColor(i: number): void;
  /** Copies the GPU data of instance `from` over instance `to` (a hole filled). */
  protected abstract move(from: number, to: number): void;
  /** Sets the drawn count and hands the written ranges to the renderer. */
  abstract flush(): void;

  get count(): number {
    return this.slots.length;
  }

  protected ensureCapacity(n: number): void {
    if (n <= this.capacity()) return;
    let next = this.capacity();
    while (next < n) next *= 2;
    this.grow(next);
    const positions = new Float32Array(next * 3);
    positions.set(this.positions);
    this.positions = positions;
  }

  protected markPose(i: number): void {
    if (i < this.first) this.first = i;
    if (i > this.last) this.last = i;
  }

  protected markColor(i: number): void {
    if (i < this.colFirst) this.colFirst = i;
    if (i > this.colLast) this.colLast = i;
  }

  append(slot: Slot): void {
    this.ensureCapacity(this.slots.length + 1);
    slot.layer = this;
    slot.index = this.slots.length;
    slot.live = this.live;
    this.slots.push(slot);
  }

  /** Removes the instance at `i`: the last one moves into the hole (data and slot). */
  private removeAt(i: number): void {
    const last = this.slots.length - 1;
    if (i !== last) {
      this.matrices().copyWithin(i * 16, last * 16, last * 16 + 16);
      this.colors().copyWithin(i * 3, last * 3, last * 3 + 3);
      this.positions.copyWithin(i * 3, last * 3, last * 3 + 3);
      this.move(last, i);
      const moved = this.slots[last];
      this.slots[i] = moved;
      moved.index = i;
      this.markPose(i);
      this.markColor(i);
    }
    this.slots.pop();
  }

  remove(slot: Slot): void {
    this.removeAt(slot.index);
  }

  /** Moves an agent's instance, as drawn, to another layer of its type. */
  transfer(slot: Slot, to: Layer): void {
    const i = slot.index;
    to.append(slot);
    const j = slot.index;
    to.matrices().set(this.matrices().subarray(i * 16, i * 16 + 16), j * 16);
    to.colors().set(this.colors().subarray(i * 3, i * 3 + 3), j * 3);
    to.positions.set(this.positions.subarray(i * 3, i * 3 + 3), j * 3);
    to.emitPose(j);
    to.emitColor(j);
    to.markPose(j);
    to.markColor(j);
    this.removeAt(i);
  }

  writePose(slot: Slot, x: number, y: number, z: number, roll: number, pitch: number, yaw: number): void {
    const i = slot.index;
    writeMatrix(this.matrices(), i * 16, x, y, z, roll, pitch, yaw, 1);
    this.positions[i * 3] = x;
    this.positions[i * 3 + 1] = y;
    this.positions[i * 3 + 2] = z;
    this.emitPose(i);
    this.markPose(i);
  }

  writeColor(slot: Slot, color: THREE.Color): void {
    const c = this.colors();
    const i = slot.index;
    c[i * 3] = color.r;
    c[i * 3 + 1] = color.g;
    c[i * 3 + 2] = color.b;
    this.emitColor(i);
    this.markColor(i);
  }

  forEach(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    const p = this.positions;
    for (let i = 0; i < this.slots.length; i++) fn(this.slots[i].record, p[i * 3], p[i * 3 + 1], p[i * 3 + 2]);
  }

  protected resetMarks(): void {
    this.first = this.colFirst = Infinity;
    this.last = this.colLast = -1;
  }
}

/** Full models: one InstancedMesh; its instance buffers are the CPU copies. */
export class InstancedLayer extends Layer {
  mesh: THREE.InstancedMesh;

  constructor(
    type: VehicleType,
    detail: Detail,
    private readonly geometry: THREE.BufferGeometry,
    readonly material: THREE.Material,
    private readonly parent: THREE.Object3D,
  ) {
    super(type, detail);
    this.mesh = this.create(256);
  }

  private create(capacity: number): THREE.InstancedMesh {
    const mesh = new THREE.InstancedMesh(this.geometry, this.material, capacity);
    mesh.name = this.detail === 'full' ? `fleet-${this.type}` : `fleet-${this.type}-${this.detail}`;
    mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    mesh.instanceColor = new THREE.InstancedBufferAttribute(new Float32Array(capacity * 3), 3);
    mesh.instanceColor.setUsage(THREE.DynamicDrawUsage);
    mesh.frustumCulled = false; // instances move; the mesh's bounding sphere would not follow them
    mesh.count = 0;
    this.parent.add(mesh);
    return mesh;
  }

  matrices(): Float32Array {
    return this.mesh.instanceMatrix.array as Float32Array;
  }

  colors(): Float32Array {
    return this.mesh.instanceColor!.array as Float32Array;
  }

  protected capacity(): number {
    return this.mesh.instanceMatrix.count;
  }

  protected grow(n: number): void {
    const old = this.mesh;
    this.mesh = this.create(n);
    this.matrices().set(old.instanceMatrix.array);
    this.colors().set(old.instanceColor!.array);
    this.mesh.count = old.count;
    this.parent.remove(old);
    old.dispose();
  }

  protected emitPose(): void {} // the matrix is the GPU data
  protected emitColor(): void {}
  protected move(): void {}

  flush(): void {
    this.mesh.count = this.slots.length;
    markUpload(this.mesh.instanceMatrix, this.first, this.last);
    markUpload(this.mesh.instanceColor!, this.colFirst, this.colLast);
    this.resetMarks();
  }
}

/**
 * Far models and stale markers: one Mesh; agent i owns vertices [i * K, (i + 1) * K) of the model's
 * K, written in world orientation around its centre (attribute `camCenter`), and a fixed index range.
 */
export class MergedLayer extends Layer {
  readonly mesh: THREE.Mesh;
  private readonly geometry = new THREE.BufferGeometry();
  private readonly model: Float32Array;
  private readonly modelIndex: ArrayLike<number>;
  private readonly k: number;
  private cap = 0;
  private cpuMatrices = new Float32Array(0);
  private cpuColors = new Float32Array(0);
  /** The GPU attributes' arrays (replaced when the layer grows). */
  private pos: Float32Array = new Float32Array(0);
  private cen: Float32Array = new Float32Array(0);
  private col: Float32Array = new Float32Array(0);

  constructor(type: VehicleType, detail: Detail, model: THREE.BufferGeometry, material: THREE.Material, parent: THREE.Object3D) {
    super(type, detail);
    this.model = Float32Array.from(model.getAttribute('position').array as ArrayLike<number>);
    this.k = this.model.length / 3;
    this.modelIndex = model.index ? (model.index.array as ArrayLike<number>) : Array.from({ length: this.k }, (_, i) => i);
    this.mesh = new THREE.Mesh(this.geometry, material);
    this.mesh.name = `fleet-${type}-${detail}`;
    this.mesh.frustumCulled = false;
    this.grow(256);
    parent.add(this.mesh);
  }

  /** Vertices per agent. */
  get verticesPerAgent(): number {
    return this.k;
  }

  matrices(): Float32Array {
    return this.cpuMatrices;
  }

  colors(): Float32Array {
    return this.cpuColors;
  }

  protected capacity(): number {
    return this.cap;
  }

  protected grow(n: number): void {
    const k = this.k;
    const keep = <T extends Float32Array | Uint32Array>(old: T | undefined, next: T): T => {
      if (old) next.set(old.subarray(0, Math.min(old.length, next.length)));
      return next;
    };
    const attr = (name: string) => this.geometry.getAttribute(name)?.array as Float32Array | undefined;
    const position = keep(attr('position'), new Float32Array(n * k * 3));
    const center = keep(attr('camCenter'), new Float32Array(n * k * 3));
    const color = keep(attr('color'), new Float32Array(n * k * 3));
    const index = new Uint32Array(n * this.modelIndex.length);
    for (let a = 0, o = 0; a < n; a++) for (let j = 0; j < this.modelIndex.length; j++) index[o++] = a * k + this.modelIndex[j];
    const dynamic = (array: Float32Array) => new THREE.BufferAttribute(array, 3).setUsage(THREE.DynamicDrawUsage);
    // A new geometry's buffers: three re-creates the GL buffers when the attribute objects change.
    this.geometry.dispose();
    this.geometry.setAttribute('position', dynamic(position));
    this.geometry.setAttribute('camCenter', dynamic(center));
    this.geometry.setAttribute('color', dynamic(color));
    this.geometry.setIndex(new THREE.BufferAttribute(index, 1));
    this.geometry.setDrawRange(0, this.slots.length * this.modelIndex.length);
    this.pos = position;
    this.cen = center;
    this.col = color;
    this.cpuMatrices = keep(this.cpuMatrices, new Float32Array(n * 16));
    this.cpuColors = keep(this.cpuColors, new Float32Array(n * 3));
    this.cap = n;
    // Everything drawn so far must go up again in the new buffers.
    if (this.slots.length > 0) {
      this.markPose(0);
      this.markPose(this.slots.length - 1);
      this.markColor(0);
      this.markColor(this.slots.length - 1);
    }
  }

  protected emitPose(i: number): void {
    const m = this.cpuMatrices;
    const o = i * 16;
    const pos = this.pos;
    const cen = this.cen;
    const model = this.model;
    const m0 = m[o], m1 = m[o + 1], m2 = m[o + 2], m4 = m[o + 4], m5 = m[o + 5], m6 = m[o + 6], m8 = m[o + 8], m9 = m[o + 9], m10 = m[o + 10];
    const x = m[o + 12], y = m[o + 13], z = m[o + 14];
    for (let v = 0, w = i * this.k * 3; v < model.length; v += 3, w += 3) {
      const a = model[v];
      const b = model[v + 1];
      const c = model[v + 2];
      pos[w] = m0 * a + m4 * b + m8 * c;
      pos[w + 1] = m1 * a + m5 * b + m9 * c;
      pos[w + 2] = m2 * a + m6 * b + m10 * c;
      cen[w] = x;
      cen[w + 1] = y;
      cen[w + 2] = z;
    }
  }

  protected emitColor(i: number): void {
    const c = this.cpuColors;
    const col = this.col;
    const r = c[i * 3], g = c[i * 3 + 1], b = c[i * 3 + 2];
    for (let v = 0, w = i * this.k * 3; v < this.k; v++, w += 3) {
      col[w] = r;
      col[w + 1] = g;
      col[w + 2] = b;
    }
  }

  protected move(from: number, to: number): void {
    const n = this.k * 3;
    for (const a of [this.pos, this.cen, this.col]) a.copyWithin(to * n, from * n, from * n + n);
  }

  flush(): void {
    this.geometry.setDrawRange(0, this.slots.length * this.modelIndex.length);
    const k = this.k;
    const g = this.geometry;
    // Ranges in vertices: agent i's are [i * k, (i + 1) * k).
    markUpload(g.getAttribute('position') as THREE.BufferAttribute, this.first * k, (this.last + 1) * k - 1);
    markUpload(g.getAttribute('camCenter') as THREE.BufferAttribute, this.first * k, (this.last + 1) * k - 1);
    markUpload(g.getAttribute('color') as THREE.BufferAttribute, this.colFirst * k, (this.colLast + 1) * k - 1);
    this.resetMarks();
  }

  /** The GPU vertex attributes (tests): `position` (rotated model), `camCenter`, `color`. */
  attribute(name: 'position' | 'camCenter' | 'color'): THREE.BufferAttribute {
    return this.geometry.getAttribute(name) as THREE.BufferAttribute;
  }
}
