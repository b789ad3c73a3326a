import * as THREE from 'three';
import type { NoFlyZone, WindSpec } from '@cam/protocol';
import { WindField } from '@cam/sim';
import type { ToEnu } from '../scene/overlays';

// Weather in the airspace: the world's wind as a grid of arrows (length by speed, re-read from the
// field twice a second so gusts move them), and moving hazard cells (zones with a `cell`) as cylinders
// that drift with the cell, from floor to ceiling, until the cell ends. The zone the cell closes is
// drawn by the ordinary zone overlay.

export interface DrawnCell {
  zoneId: string;
  /** Centre drawn now, ENU metres. */
  center: [number, number];
  radius: number;
}

const GRID = 5;
const SPACING = 400;
const ARROW_HEIGHT = 120;
/** Metres of arrow per m/s of wind. */
const ARROW_SCALE = 25;
const WIND_REFRESH_MS = 500;

export class WeatherOverlay {
  readonly group = new THREE.Group();
  private readonly arrows: THREE.ArrowHelper[] = [];
  private field: WindField | null = null;
  private epoch: number | undefined;
  private windKey = 'none';
  private lastWind = -Infinity;
  private readonly cells = new Map<string, { zone: NoFlyZone; mesh: THREE.Mesh; east: number; north: number }>();
  drawnCells: DrawnCell[] = [];

  constructor(private readonly toEnu: ToEnu) {
    this.group.name = 'weather';
  }

  /** The world's wind (from Welcome); undefined: still air, no arrows. */
  setWind(wind: WindSpec | undefined): void {
    const key = wind ? JSON.stringify(wind) : 'none';
    if (key === this.windKey) return;
    this.windKey = key;
    for (const a of this.arrows) {
      this.group.remove(a);
      a.dispose();
    }
    this.arrows.length = 0;
    this.field = null;
    if (!wind) return;
    try {
      this.field = new WindField(wind);
    } catch {
      return; // the hub validated it; a field the sim refuses draws nothing
    }
    this.epoch = wind.epoch;
    const half = ((GRID - 1) * SPACING) / 2;
    for (let i = 0; i < GRID; i++) {
      for (let j = 0; j < GRID; j++) {
        const arrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(i * SPACING - half, j * SPACING - half, ARROW_HEIGHT), 1, 0x6fc3ff, 30, 16);
        arrow.name = 'wind-arrow';
        this.arrows.push(arrow);
        this.group.add(arrow);
      }
    }
    this.lastWind = -Infinity;
  }

  /** Replaces the moving cells with those of the active zones that carry one. */
  setZones(zones: Iterable<NoFlyZone>): void {
    const wanted = new Map<string, NoFlyZone>();
    for (const z of zones) if (z.active && z.cell) wanted.set(z.id, z);
    for (const [id, c] of this.cells) {
      if (wanted.get(id) === c.zone) continue;
      this.group.remove(c.mesh);
      c.mesh.geometry.dispose();
      (c.mesh.material as THREE.Material).dispose();
      this.cells.delete(id);
    }
    for (const [id, zone] of wanted) {
      if (this.cells.has(id)) continue;
      const cell = zone.cell!;
      const height = zone.ceiling - zone.floor;
      const geometry = new THREE.CylinderGeometry(cell.radius, cell.radius, height, 48, 1, true);
      geometry.rotateX(Math.PI / 2); // the cylinder's axis up (ENU z)
      const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color: 0x9b59ff, transparent: true, opacity: 0.3, depthWrite: false, side: THREE.DoubleSide }));
      mesh.name = `cell-${id}`;
      mesh.renderOrder = 3;
      mesh.frustumCulled = false;
      const [east, north] = this.toEnu({ lat: cell.center.lat, lon: cell.center.lon, alt: 0 });
      mesh.position.set(east, north, zone.floor + height / 2);
      this.cells.set(id, { zone, mesh, east, north });
      this.group.add(mesh);
    }
  }

  /** Moves the cells and turns the arrows for hub time `hubNowMs`; `nowMs` paces the wind refresh. */
  update(hubNowMs: number, nowMs: number): void {
    const drawn: DrawnCell[] = [];
    for (const [id, c] of this.cells) {
      const cell = c.zone.cell!;
      const live = hubNowMs < cell.until;
      c.mesh.visible = live;
      if (!live) continue;
      const dt = Math.max(0, hubNowMs - cell.at) / 1000;
      const x = c.east + cell.velocity[0] * dt;
      const y = c.north + cell.velocity[1] * dt;
      c.mesh.position.x = x;
      c.mesh.position.y = y;
      drawn.push({ zoneId: id, center: [x, y], radius: cell.radius });
    }
    this.drawnCells = drawn;
    if (!this.field || nowMs - this.lastWind < WIND_REFRESH_MS) return;
    this.lastWind = nowMs;
    const t = this.epoch === undefined ? 0 : (hubNowMs - this.epoch) / 1000;
    const w = new Float64Array(3);
    const dir = new THREE.Vector3();
    for (const arrow of this.arrows) {
      this.field.at([arrow.position.x, arrow.position.y, arrow.position.z], t, w);
      const speed = Math.hypot(w[0], w[1], w[2]);
      arrow.visible = speed > 0.05;
      if (!arrow.visible) continue;
      dir.set(w[0] / speed, w[1] / speed, w[2] / speed);
      arrow.setDirection(dir);
      arrow.setLength(Math.max(40, speed * ARROW_SCALE), 30, 16);
    }
  }

  /** Number of wind arrows drawn (visible). */
  arrowCount(): number {
    return this.arrows.filter((a) => a.visible).length;
  }
}
