import * as THREE from 'three';
import type { Vec3 } from '@cam/protocol';
import type { SearchTrack } from '../sar';

// SAR units' search tracks: each unit's commanded waypoints as a line (the lawnmower strips or the
// expanding square) and the path it has flown since it was tasked, sampled from its positions.
// Lines are rebuilt only when a track changes; the flown paths grow in preallocated buffers.

const PALETTE = [0xff7a00, 0xd6336c, 0x7048e8, 0x1098ad, 0x37b24d, 0xf59f00];
const FLOWN_POINTS = 3_600; // an hour at one sample a second

interface UnitLines {
  key: string;
  planned: THREE.Line;
  flown: THREE.Line;
  n: number;
  last: [number, number, number] | undefined;
}

export class SearchTracks {
  readonly group = new THREE.Group();
  private readonly units = new Map<string, UnitLines>();

  constructor() {
    this.group.name = 'sar-search-tracks';
  }

  /** Draws these tracks; `position(id)` is where a unit is now (ENU), for its flown path. */
  update(tracks: SearchTrack[], position: (unitId: string) => [number, number, number] | undefined): void {
    const seen = new Set<string>();
    tracks.forEach((t, i) => {
      const id = `${t.operationId}/${t.unitId}`;
      seen.add(id);
      // A new command is a new array: compare contents cheaply by length and ends.
      const w = t.waypoints;
      const key = `${w.length}:${w[0].join(',')}:${w[w.length - 1].join(',')}`;
      let u = this.units.get(id);
      if (u && u.key !== key) {
        this.drop(id, u);
        u = undefined;
      }
      if (!u) u = this.add(id, key, w, PALETTE[i % PALETTE.length]);
      const p = position(t.unitId);
      if (p && (!u.last || Math.hypot(p[0] - u.last[0], p[1] - u.last[1], p[2] - u.last[2]) >= 2) && u.n < FLOWN_POINTS) {
        const attr = u.flown.geometry.getAttribute('position') as THREE.BufferAttribute;
        attr.setXYZ(u.n, p[0], p[1], p[2]);
        u.n++;
        u.last = p;
        attr.needsUpdate = true;
        u.flown.geometry.setDrawRange(0, u.n);
      }
    });
    for (const [id, u] of this.units) if (!seen.has(id)) this.drop(id, u);
  }

  /** How many unit tracks are drawn. */
  get count(): number {
    return this.units.size;
  }

  private add(id: string, key: string, waypoints: Vec3[], color: number): UnitLines {
    const planned = new THREE.Line(
      new THREE.BufferGeometry().setFromPoints(waypoints.map((p) => new THREE.Vector3(p[0], p[1], p[2]))),
      new THREE.LineDashedMaterial({ color, dashSize: 8, gapSize: 5, transparent: true, opacity: 0.9 }),
    );
    planned.computeLineDistances();
    const flownGeometry = new THREE.BufferGeometry();
    flownGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(FLOWN_POINTS * 3), 3).setUsage(THREE.DynamicDrawUsage));
    flownGeometry.setDrawRange(0, 0);
    const flown = new THREE.Line(flownGeometry, new THREE.LineBasicMaterial({ color }));
    flown.frustumCulled = false; // its bounding sphere would be stale as it grows
    planned.name = `track-${id}`;
    flown.name = `flown-${id}`;
    this.group.add(planned, flown);
    const u: UnitLines = { key, planned, flown, n: 0, last: undefined };
    this.units.set(id, u);
    return u;
  }

  private drop(id: string, u: UnitLines): void {
    for (const line of [u.planned, u.flown]) {
      this.group.remove(line);
      line.geometry.dispose();
      (line.material as THREE.Material).dispose();
    }
    this.units.delete(id);
  }
}
