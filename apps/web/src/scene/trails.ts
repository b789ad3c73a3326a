import * as THREE from 'three';
import type { AgentRecord } from '../store';
import { ownerColor } from './fleet';

// Short trails behind live agents (ones with states coming in: a stale agent does not move, so it
// has no trail), all in one LineSegments buffer (one draw call). Each live agent keeps a ring of its
// last POINTS positions, sampled at SAMPLE_HZ; the buffer is rewritten only when a sample is taken,
// so the GPU upload happens a few times a second, not every frame. Only the MAX_DRAWN_TRAILS agents nearest
// the camera (and every one in `always`: the selection) have their trail drawn: measured under a
// software rasteriser, 3,000 trails of 12 segments cost a third of a frame (13 of 40 ms) for lines a
// few pixels long among vehicles drawn 14 px large. Every live agent's ring is still sampled, so a
// trail that comes into the nearest set is drawn with its history at once.

const POINTS = 13;
const SEGMENTS = POINTS - 1;
const SAMPLE_HZ = 4;
/** Trails drawn at most (beyond the ones `always` names). */
export const MAX_DRAWN_TRAILS = 300;

interface Ring {
  xyz: Float32Array;
  head: number;
  n: number;
  /** The sample that last saw the agent: rings of agents no longer passed in are dropped. */
  seen: number;
}

/** Where the camera is and which agents always get their trail drawn. */
export interface TrailFocus {
  eye: { x: number; y: number; z: number };
  always?: ReadonlySet<string>;
}

export class Trails {
  readonly lines: THREE.LineSegments;
  private readonly rings = new Map<string, Ring>();
  private capacity = 0;
  private lastSample = 0;
  private samples = 0;
  private readonly geometry = new THREE.BufferGeometry();
  private distances = new Float64Array(0);
  private drawnCount = 0;
  enabled = true;

  constructor() {
    const material = new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.85, depthWrite: false });
    this.lines = new THREE.LineSegments(this.geometry, material);
    this.lines.name = 'trails';
    this.lines.frustumCulled = false;
    this.grow(512);
  }

  private grow(agents: number): void {
    this.capacity = agents;
    const positions = new THREE.BufferAttribute(new Float32Array(agents * SEGMENTS * 6), 3).setUsage(THREE.DynamicDrawUsage);
    const colors = new THREE.BufferAttribute(new Float32Array(agents * SEGMENTS * 6), 3).setUsage(THREE.DynamicDrawUsage);
    this.geometry.setAttribute('position', positions);
    this.geometry.setAttribute('color', colors);
    this.geometry.setDrawRange(0, 0);
  }

  /** Agents whose trail is sampled (every live one passed in; see `drawn`). */
  get count(): number {
    return this.rings.size;
  }

  /** Agents with a trail drawn after the last sample. */
  get drawn(): number {
    return this.drawnCount;
  }

  /**
   * Call once per frame with the agents to trail (`count` of them); samples and rewrites at
   * SAMPLE_HZ. With `focus`, only the MAX_DRAWN_TRAILS nearest its eye (and its `always`) are drawn.
   */
  update(nowMs: number, each: (fn: (r: AgentRecord, x: number, y: number, z: number) => void) => void, count: number, focus?: TrailFocus): void {
    this.lines.visible = this.enabled;
    if (!this.enabled || nowMs - this.lastSample < 1000 / SAMPLE_HZ) return;
    this.lastSample = nowMs;
    const sample = ++this.samples;
    const limit = focus && count > MAX_DRAWN_TRAILS ? this.nearestBound(each, count, focus) : Infinity;
    const always = focus?.always;
    const drawnMax = focus ? Math.min(count, MAX_DRAWN_TRAILS + (always?.size ?? 0)) : count;
    if (drawnMax > this.capacity) {
      let c = this.capacity;
      while (c < drawnMax) c *= 2;
      this.grow(c);
    }
    const pos = this.geometry.getAttribute('position').array as Float32Array;
    const col = this.geometry.getAttribute('color').array as Float32Array;
    let v = 0; // vertex index
    let near = 0; // drawn for being near (ties at the bound stop at MAX_DRAWN_TRAILS)
    let drawn = 0;
    const eye = focus?.eye;
    each((r, x, y, z) => {
      let ring = this.rings.get(r.id);
      if (!ring) {
        ring = { xyz: new Float32Array(POINTS * 3), head: 0, n: 0, seen: sample };
        this.rings.set(r.id, ring);
      }
      ring.seen = sample;
      ring.xyz[ring.head * 3] = x;
      ring.xyz[ring.head * 3 + 1] = y;
      ring.xyz[ring.head * 3 + 2] = z;
      ring.head = (ring.head + 1) % POINTS;
      ring.n = Math.min(POINTS, ring.n + 1);
      if (always?.has(r.id)) {
        // drawn whatever its distance
      } else if (eye) {
        const d = (x - eye.x) ** 2 + (y - eye.y) ** 2 + (z - eye.z) ** 2;
        if (d > limit || near >= MAX_DRAWN_TRAILS) return;
        near++;
      }
      drawn++;
      const c = ownerColor(r);
      // Oldest to newest; fade the colour towards grey with age.
      for (let s = 0; s < ring.n - 1; s++) {
        const a = (ring.head - ring.n + s + POINTS) % POINTS;
        const b = (a + 1) % POINTS;
        const fade = (s + 1) / SEGMENTS;
        v = put(pos, col, v, ring.xyz, a, fade - 1 / SEGMENTS, c);
        v = put(pos, col, v, ring.xyz, b, fade, c);
      }
    });
    this.drawnCount = drawn;
    for (const [id, ring] of this.rings) if (ring.seen !== sample) this.rings.delete(id);
    this.geometry.setDrawRange(0, v);
    const pa = this.geometry.getAttribute('position') as THREE.BufferAttribute;
    const ca = this.geometry.getAttribute('color') as THREE.BufferAttribute;
    pa.clearUpdateRanges();
    pa.addUpdateRange(0, v * 3);
    pa.needsUpdate = true;
    ca.clearUpdateRanges();
    ca.addUpdateRange(0, v * 3);
    ca.needsUpdate = true;
  }

  /** The squared distance from the eye of the MAX_DRAWN_TRAILS-th nearest agent not in `always`. */
  private nearestBound(each: (fn: (r: AgentRecord, x: number, y: number, z: number) => void) => void, count: number, focus: TrailFocus): number {
    if (this.distances.length < count) this.distances = new Float64Array(Math.max(count, this.distances.length * 2));
    const { eye, always } = focus;
    let n = 0;
    each((r, x, y, z) => {
      if (always?.has(r.id) || n >= this.distances.length) return;
      this.distances[n++] = (x - eye.x) ** 2 + (y - eye.y) ** 2 + (z - eye.z) ** 2;
    });
    if (n <= MAX_DRAWN_TRAILS) return Infinity;
    // A typed sort of a few thousand numbers, four times a second.
    const sorted = this.distances.subarray(0, n).sort();
    return sorted[MAX_DRAWN_TRAILS - 1];
  }
}

/** Writes one trail vertex (ring point `idx`, colour faded by `f`) at vertex `v`; returns v + 1. */
function put(pos: Float32Array, col: Float32Array, v: number, xyz: Float32Array, idx: number, f: number, c: THREE.Color): number {
  pos[v * 3] = xyz[idx * 3];
  pos[v * 3 + 1] = xyz[idx * 3 + 1];
  pos[v * 3 + 2] = xyz[idx * 3 + 2];
  col[v * 3] = 0.55 + (c.r - 0.55) * f;
  col[v * 3 + 1] = 0.6 + (c.g - 0.6) * f;
  col[v * 3 + 2] = 0.65 + (c.b - 0.65) * f;
  return v + 1;
}
