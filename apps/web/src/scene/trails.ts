import * as THREE from 'three';
import type { AgentRecord } from '../store';
import { ownerColor } from './fleet';

// Short trails behind every live agent (one with states coming in: a stale agent does not move, so
// it has no trail), all in one LineSegments buffer (one draw call). Each agent keeps a ring of its
// last POINTS positions, sampled at SAMPLE_HZ; the buffer is rewritten only when a sample is taken,
// so the GPU upload happens a few times a second, not every frame.

const POINTS = 13;
const SEGMENTS = POINTS - 1;
const SAMPLE_HZ = 4;

interface Ring {
  xyz: Float32Array;
  head: number;
  n: number;
  /** The sample that last saw the agent: rings of agents no longer passed in are dropped. */
  seen: number;
}

export class Trails {
  readonly lines: THREE.LineSegments;
  private readonly rings = new Map<string, Ring>();
  private capacity = 0;
  private lastSample = 0;
  private samples = 0;
  private readonly geometry = new THREE.BufferGeometry();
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

  /** Agents with a trail now. */
  get count(): number {
    return this.rings.size;
  }

  /** Call once per frame with the agents to trail; samples and rewrites at SAMPLE_HZ. */
  update(nowMs: number, each: (fn: (r: AgentRecord, x: number, y: number, z: number) => void) => void, count: number): void {
    this.lines.visible = this.enabled;
    if (!this.enabled || nowMs - this.lastSample < 1000 / SAMPLE_HZ) return;
    this.lastSample = nowMs;
    if (count > this.capacity) {
      let c = this.capacity;
      while (c < count) c *= 2;
      this.grow(c);
    }
    const pos = this.geometry.getAttribute('position').array as Float32Array;
    const col = this.geometry.getAttribute('color').array as Float32Array;
    const sample = ++this.samples;
    let v = 0; // vertex index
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
