import * as THREE from 'three';
import type { VehicleType } from '@cam/protocol';
import { newPose } from '../interpolation';
import { STALE_MS, type AgentRecord, type AgentStore } from '../store';
import { InstancedLayer, MergedLayer, type Detail, type Layer, type Slot } from './fleetLayers';
import { tetrahedron, quadrotorFarGeometry, quadrotorGeometry, vtolFarGeometry, vtolGeometry } from './vehicleGeometry';

export { writeMatrix, type Detail } from './fleetLayers';

// Draws every agent the tab knows: per vehicle type, one InstancedMesh for the live agents drawn
// large enough to show their full model, one for the live agents drawn small (an 8-vertex far model)
// and one for the stale ones (a 4-vertex marker): six draw calls whatever the count. The per-frame
// work follows what changed, not the world's size:
// - an instance is rewritten only while its agent interpolates: after a new state, until the track
//   settles (a single state, or extrapolation at its limit); a settled agent costs nothing;
// - an agent whose states stopped (none for the store's stale time: outside the region the tab asks
//   states for, or the hub away) moves to the stale layer, drawn dimmed as a marker at its last
//   drawn pose, and is not touched again until a state arrives; the GPU then draws 6 vertices for
//   it instead of about a thousand;
// - the minimum on-screen size is applied in the vertex shader from the camera distance, so a
//   camera move rewrites nothing;
// - colours change only for agents whose owner, liveness, selection or hover changed;
// - level of detail: a live agent is drawn with its full model (about a thousand vertices) only while
//   it is drawn at least FULL_MODEL_PX large (the camera is near), with at most MAX_FULL_MODELS of a
//   type; the others get the far model, so that a software rasteriser is not fed millions of vertices
//   for vehicles a few pixels across. The choice is made when an instance is rewritten anyway, and
//   for agents that do not move (the camera did) by moving at most REBIN_PER_FRAME instances a frame
//   between the two layers: a camera move rewrites no pose.
// Agents join, leave and change layers by moving single instances (no re-sort); a membership change
// costs one pass over the store's records, without rewriting instances.

export const VEHICLE_TYPES: readonly VehicleType[] = ['vtol', 'quadrotor'];

/** Characteristic size (m) of each type, used for the minimum on-screen size. */
export const SIZE: Record<VehicleType, number> = { vtol: 11.5, quadrotor: 0.75 };
/**
 * Stale markers are drawn at least this share of the live agents' minimum size: a smaller, dimmed
 * marker says "no live state" at a glance, and under a software rasteriser the 7,000 markers of a
 * 10,000-agent world cost a share of the frame that grows with their pixels.
 */
export const STALE_MIN_SCALE = 0.6;

/** A live agent drawn at least this large (CSS px, its size after the minimum on-screen size) gets its full model. */
export const FULL_MODEL_PX = 32;
/** ...and keeps it until drawn smaller than this (hysteresis: no flicker at the threshold). */
export const FULL_MODEL_LEAVE_PX = 26;
/** Full models of one type at most (about 330,000 vertices for VTOLs); beyond, the far model. */
export const MAX_FULL_MODELS = 250;
/** Agents that did not move change detail layer at most this many per frame (after a camera move). */
export const REBIN_PER_FRAME = 400;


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

type OwnerColorKey = Exclude<keyof typeof OWNER_COLORS, 'selected' | 'hovered'>;

/** Not live: the owner's colour most of the way to a slate grey, so it reads as "last known". */
const DIMMED = Object.fromEntries(
  (Object.keys(OWNER_COLORS) as (keyof typeof OWNER_COLORS)[]).map((k) => [k, OWNER_COLORS[k].clone().lerp(new THREE.Color(0x4a5058), 0.7)]),
) as Record<keyof typeof OWNER_COLORS, THREE.Color>;

function ownerKey(r: AgentRecord): OwnerColorKey {
  return r.owned ? 'own' : r.ownerKind;
}

export function ownerColor(r: AgentRecord): THREE.Color {
  return OWNER_COLORS[ownerKey(r)];
}

/** The colour an instance is drawn in: selection over hover over owner; dimmed when not live. */
export function drawnColor(r: AgentRecord, live: boolean, selected: boolean, hovered: boolean): THREE.Color {
  if (selected) return OWNER_COLORS.selected;
  if (hovered) return OWNER_COLORS.hovered;
  return live ? ownerColor(r) : DIMMED[ownerKey(r)];
}

/** What the renderer needs of a fleet drawer (this one, the kept full-rewrite one, the naive one). */
export interface FleetLike {
  readonly group: THREE.Group;
  /** Minimum on-screen size of a vehicle in pixels; 0 draws true size. */
  minPixels: number;
  /** Takes in the store's changes: its membership when `membership` differs from the last call, then the touched records. */
  sync(store: AgentStore, membership: number): void;
  update(nowMs: number, camera: THREE.PerspectiveCamera, viewportHeight: number, selected: ReadonlySet<string>, hovered?: string): void;
  /** Every drawn agent with its drawn position (picking, framing). */
  forEachDrawn(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void;
  /** The live agents only (trails). */
  forEachLive(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void;
  /** Writes where an agent is drawn into `out`; false when it is not drawn. */
  positionOf(id: string, out: [number, number, number]): boolean;
  drawnCount(): number;
  liveCount(): number;
  /** Of the live ones, those drawn with their full model (the others with the far model). */
  fullCount(): number;
}

/**
 * Lambert with the minimum on-screen size in the vertex shader: `declarations` join the shader's
 * uniforms (camPxFactor and camSize are there), `vertex` runs after three's begin_vertex and scales
 * the model by max(1, pxFactor * distance to the camera / size).
 */
function sizedLambert(size: number, pxFactor: { value: number }, options: THREE.MeshLambertMaterialParameters, declarations: string, vertex: string, key: string): THREE.MeshLambertMaterial {
  const material = new THREE.MeshLambertMaterial({ color: 0xffffff, ...options });
  // The model size in metres the minimum on-screen size applies to (smaller on screen for a larger one).
  material.userData.camSize = size;
  material.onBeforeCompile = (shader) => {
    shader.uniforms.camPxFactor = pxFactor;
    shader.uniforms.camSize = { value: size };
    shader.vertexShader = shader.vertexShader
      .replace('#include <common>', `#include <common>\nuniform float camPxFactor;\nuniform float camSize;${declarations}`)
      .replace('#include <begin_vertex>', `#include <begin_vertex>\n${vertex}`);
  };
  material.customProgramCacheKey = () => key;
  return material;
}

/** For an instanced layer: each instance is scaled about its origin, as the matrices used to be on the CPU. */
function minSizeMaterial(size: number, pxFactor: { value: number }, vertexColors: boolean, flatShading = false): THREE.MeshLambertMaterial {
  // flatShading: the low-poly models share their vertices between faces (indexed), normals come from derivatives.
  return sizedLambert(
    size,
    pxFactor,
    { vertexColors, flatShading },
    '',
    `#ifdef USE_INSTANCING
  vec3 camInstanceAt = (modelMatrix * instanceMatrix * vec4(0.0, 0.0, 0.0, 1.0)).xyz;
  transformed *= max(1.0, camPxFactor * distance(camInstanceAt, cameraPosition) / camSize);
#endif`,
    'cam-fleet-min-size',
  );
}

/** For a merged layer (fleetLayers.ts): each vertex is the agent's centre plus its rotated model offset, and the offset is scaled. */
function mergedMaterial(size: number, pxFactor: { value: number }): THREE.MeshLambertMaterial {
  return sizedLambert(
    size,
    pxFactor,
    { vertexColors: true, flatShading: true },
    '\nattribute vec3 camCenter;',
    '  transformed = camCenter + position * max(1.0, camPxFactor * distance(camCenter, cameraPosition) / camSize);',
    'cam-fleet-merged-min-size',
  );
}

/** The stale marker: an elongated tetrahedron along the body's x axis, `length` metres long (4 vertices). */
function staleGeometry(length: number): THREE.BufferGeometry {
  return tetrahedron(length, length * 0.55, length * 0.3);
}

export class Fleet implements FleetLike {
  readonly group = new THREE.Group();
  /** Live agents drawn with the full model, with the far model; stale markers. */
  private readonly layers: Record<VehicleType, InstancedLayer>;
  private readonly far: Record<VehicleType, MergedLayer>;
  private readonly stale: Record<VehicleType, MergedLayer>;
  private readonly all: Layer[];
  private readonly slots = new Map<string, Slot>();
  private readonly pose = newPose();
  private membership = -1;
  private pass = 0;
  private staleAfterMs = STALE_MS;
  /** Ids drawn highlighted (bit 2 selected, bit 1 hovered) as of the last update. */
  private readonly highlighted = new Map<string, number>();
  private selected: ReadonlySet<string> = new Set();
  private hovered: string | undefined;
  private readonly pxFactor = { value: 0 };
  minPixels = 14;
  /** Instance poses written by the last update (agents that moved or joined). */
  written = 0;
  /** Instances the last update moved between the full and the far layer. */
  rebinned = 0;
  /** Full models of a type at most, and how many not-moving agents change layer per frame. */
  maxFull = MAX_FULL_MODELS;
  rebinPerFrame = REBIN_PER_FRAME;
  private lodOn = true;
  private rebinAll = false;
  private updates = 0;

  constructor() {
    this.group.name = 'fleet';
    const full = (type: VehicleType, geometry: THREE.BufferGeometry) => new InstancedLayer(type, 'full', geometry, minSizeMaterial(SIZE[type], this.pxFactor, true), this.group);
    // `size`: the model size the minimum on-screen size applies to (a stale marker takes it for a larger model: drawn smaller).
    const merged = (type: VehicleType, detail: Detail, geometry: THREE.BufferGeometry, size = SIZE[type]) => new MergedLayer(type, detail, geometry, mergedMaterial(size, this.pxFactor), this.group);
    this.layers = { vtol: full('vtol', vtolGeometry()), quadrotor: full('quadrotor', quadrotorGeometry()) };
    this.far = { vtol: merged('vtol', 'far', vtolFarGeometry()), quadrotor: merged('quadrotor', 'far', quadrotorFarGeometry()) };
    const stale = (type: VehicleType) => merged(type, 'stale', staleGeometry(SIZE[type]), SIZE[type] / STALE_MIN_SCALE);
    this.stale = { vtol: stale('vtol'), quadrotor: stale('quadrotor') };
    this.all = [this.layers.vtol, this.layers.quadrotor, this.far.vtol, this.far.quadrotor, this.stale.vtol, this.stale.quadrotor];
  }

  /** Level of detail on (default) or off (every live agent drawn with its full model: the benchmark's baseline); all agents are re-binned by the next update. */
  get lod(): boolean {
    return this.lodOn;
  }

  set lod(on: boolean) {
    if (on === this.lodOn) return;
    this.lodOn = on;
    this.rebinAll = true;
  }

  /** The live layer a joining or reviving agent starts in, until its first update picks its detail. */
  private entry(type: VehicleType): Layer {
    return this.lodOn ? this.far[type] : this.layers[type];
  }

  sync(store: AgentStore, membership: number): void {
    this.staleAfterMs = store.staleAfterMs;
    if (membership !== this.membership) {
      this.membership = membership;
      this.resync(store);
    }
    store.drainTouched(this.onTouched);
  }

  private readonly onTouched = (r: AgentRecord): void => {
    const slot = this.slots.get(r.id);
    if (!slot || slot.record !== r) return; // joined after the last membership pass: the next one adds it
    slot.settled = false;
    if (!slot.live) slot.layer.transfer(slot, this.entry(r.type));
  };

  /** One pass over the store: adds new agents, drops gone ones, moves one whose type changed. */
  private resync(store: AgentStore): void {
    const pass = ++this.pass;
    for (const r of store.all()) {
      let slot = this.slots.get(r.id);
      if (slot && (slot.record !== r || slot.layer.type !== r.type)) {
        slot.layer.remove(slot);
        slot = undefined;
      }
      if (!slot) {
        const layer = this.entry(r.type);
        slot = { record: r, layer, index: 0, live: true, visited: -1, track: undefined, revision: -1, settled: false, colorKey: -1, seen: pass };
        this.slots.set(r.id, slot);
        // Drawn once from its track by the next update, which also decides whether it is live and its detail.
        layer.append(slot);
      }
      slot.seen = pass;
      this.refreshColor(slot); // owner changes come with a membership change
    }
    for (const [id, slot] of this.slots) {
      if (slot.seen === pass) continue;
      slot.layer.remove(slot);
      this.slots.delete(id);
    }
  }

  private refreshColor(slot: Slot): void {
    const r = slot.record;
    const sel = this.selected.has(r.id);
    const hov = this.hovered === r.id;
    // The record's version changes with its owner (and mode); the low bits with selection, hover, liveness.
    const key = r.version * 8 + (sel ? 4 : 0) + (hov ? 2 : 0) + (slot.live ? 1 : 0);
    if (slot.colorKey === key) return;
    slot.colorKey = key;
    slot.layer.writeColor(slot, drawnColor(r, slot.live, sel, hov));
  }

  /** Samples the agent's track (its state when the track is empty) and writes the instance. */
  private draw(slot: Slot, nowMs: number): void {
    const r = slot.record;
    const pose = this.pose;
    if (!r.track.sample(nowMs, pose)) {
      const s = r.state;
      for (let k = 0; k < 3; k++) {
        pose.p[k] = s.position[k];
        pose.a[k] = s.attitude[k];
      }
    }
    slot.layer.writePose(slot, pose.p[0], pose.p[1], pose.p[2], pose.a[0], pose.a[1], pose.a[2]);
    slot.track = r.track;
    slot.revision = r.track.revision;
    slot.settled = r.track.settled(nowMs);
    this.written++;
  }

  private updateHighlights(selected: ReadonlySet<string>, hovered: string | undefined): void {
    this.selected = selected;
    this.hovered = hovered;
    const recolor = (id: string) => {
      const slot = this.slots.get(id);
      if (slot) this.refreshColor(slot);
    };
    for (const [id, bits] of this.highlighted) {
      const now = (selected.has(id) ? 2 : 0) | (hovered === id ? 1 : 0);
      if (now === bits) continue;
      if (now === 0) this.highlighted.delete(id);
      else this.highlighted.set(id, now);
      recolor(id);
    }
    for (const id of selected) {
      if (this.highlighted.has(id)) continue;
      this.highlighted.set(id, 2 | (hovered === id ? 1 : 0));
      recolor(id);
    }
    if (hovered !== undefined && !this.highlighted.has(hovered)) {
      this.highlighted.set(hovered, 1);
      recolor(hovered);
    }
  }

  update(nowMs: number, camera: THREE.PerspectiveCamera, viewportHeight: number, selected: ReadonlySet<string>, hovered?: string): void {
    const tanHalf = Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2);
    this.pxFactor.value = this.minPixels > 0 ? (this.minPixels * 2 * tanHalf) / Math.max(1, viewportHeight) : 0;
    this.written = 0;
    this.rebinned = 0;
    const visit = ++this.updates;
    // Pixels one metre spans at one metre from the camera: an agent's true drawn size is SIZE * k / distance.
    const k = Math.max(1, viewportHeight) / (2 * tanHalf);
    const cam = camera.position;
    let budget = this.rebinAll ? Infinity : this.rebinPerFrame;
    this.rebinAll = false;
    this.updateHighlights(selected, hovered);
    for (const t of VEHICLE_TYPES) {
      const full = this.layers[t];
      const far = this.far[t];
      const size = SIZE[t];
      for (const layer of [full, far] as Layer[]) {
        // Backwards: an agent leaving the layer leaves its place to the last one, which was already done.
        for (let i = layer.count - 1; i >= 0; i--) {
          const slot = layer.slots[i];
          if (slot.visited === visit) continue;
          slot.visited = visit;
          const r = slot.record;
          const changed = slot.track !== r.track || slot.revision !== r.track.revision || !slot.settled;
          if (changed) this.draw(slot, nowMs);
          if (nowMs - r.receivedAt > this.staleAfterMs) {
            layer.transfer(slot, this.stale[t]);
            this.refreshColor(slot);
            continue;
          }
          if (changed || budget > 0) {
            const want = this.wantsFull(layer === full, layer.positions, slot.index, size, k, cam);
            const to = want && full.count < (this.lodOn ? this.maxFull : Infinity) ? full : !want ? far : layer;
            if (to !== layer) {
              layer.transfer(slot, to);
              this.rebinned++;
              if (!changed) budget--;
            }
          }
          if (changed) this.refreshColor(slot);
        }
      }
    }
    for (const layer of this.all) layer.flush();
  }

  /** Whether the live agent drawn at instance i of a layer should have its full model (drawn size, hysteresis). */
  private wantsFull(inFull: boolean, p: Float32Array, i: number, size: number, k: number, cam: THREE.Vector3): boolean {
    if (!this.lodOn) return true;
    const px = inFull ? FULL_MODEL_LEAVE_PX : FULL_MODEL_PX;
    if (this.minPixels >= px) return true; // drawn at least that large wherever it is
    // True size size * k / d >= px, compared squared (no square root per agent and frame).
    const dx = p[i * 3] - cam.x;
    const dy = p[i * 3 + 1] - cam.y;
    const dz = p[i * 3 + 2] - cam.z;
    const within = (size * k) / px;
    return dx * dx + dy * dy + dz * dz <= within * within;
  }

  forEachDrawn(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    for (const l of this.all) l.forEach(fn);
  }

  forEachLive(fn: (r: AgentRecord, x: number, y: number, z: number) => void): void {
    for (const t of VEHICLE_TYPES) {
      this.layers[t].forEach(fn);
      this.far[t].forEach(fn);
    }
  }

  positionOf(id: string, out: [number, number, number]): boolean {
    const slot = this.slots.get(id);
    if (!slot) return false;
    const p = slot.layer.positions;
    const i = slot.index;
    out[0] = p[i * 3];
    out[1] = p[i * 3 + 1];
    out[2] = p[i * 3 + 2];
    return true;
  }

  /** Whether an agent is drawn live (false: a dimmed marker at its last pose, or not drawn). */
  isLive(id: string): boolean {
    return this.slots.get(id)?.live ?? false;
  }

  /** How an agent is drawn: its full model, the far model, a stale marker; undefined when not drawn. */
  detailOf(id: string): Detail | undefined {
    return this.slots.get(id)?.layer.detail;
  }

  /** The instance an agent is drawn as, for tests and diagnostics: its mesh and index there, its matrix (16 floats) and colour as drawn. */
  instanceOf(id: string): { mesh: THREE.Mesh; layer: Layer; index: number; matrix: Float32Array; color: Float32Array } | undefined {
    const slot = this.slots.get(id);
    if (!slot) return undefined;
    const i = slot.index;
    return { mesh: slot.layer.mesh, layer: slot.layer, index: i, matrix: slot.layer.matrices().subarray(i * 16, i * 16 + 16), color: slot.layer.colors().subarray(i * 3, i * 3 + 3) };
  }

  drawnCount(): number {
    return this.all.reduce((n, l) => n + l.count, 0);
  }

  liveCount(): number {
    return this.layers.vtol.count + this.layers.quadrotor.count + this.far.vtol.count + this.far.quadrotor.count;
  }

  /** Live agents drawn with their full model. */
  fullCount(): number {
    return this.layers.vtol.count + this.layers.quadrotor.count;
  }
}
