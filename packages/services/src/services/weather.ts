import type { ConvoyPlan, HazardCellMotion, NoFlyZone, Vec3 } from '@cam/protocol';
import { enuToGeodetic } from '@cam/sim';
import { convexHull } from '../geometry/plane';
import { arcLengths, pointAt, project } from '../geometry/route';
import type { ServiceBus } from './bus';

// Moving hazard cells (storm cells): discs that drift at a constant velocity for a lifetime, closing the
// airspace they cover like a no-fly zone that moves. For convoys, what matters is where a cell will be
// when the convoy gets there: for each cell the service predicts the time the convoy (its leader moving
// along its current route at the plan's speed) comes closest to the cell, and closes the area the cell
// sweeps over a window of +-`margin` seconds around that time (the convex hull of its discs), as an
// ordinary NoFlyZone that the convoy service reroutes around. Without a convoy the whole remaining path is
// closed. The zone is lifted when the cell's lifetime ends.

export interface HazardCell {
  id: string;
  /** Centre at `start`, ENU metres (the height is ignored: the cell spans floor to ceiling). */
  center: Vec3;
  /** Drift, m/s east and north. */
  velocity: [number, number];
  radius: number;
  floor: number;
  ceiling: number;
  /** When the cell appears and how long it lasts, seconds (bus clock). */
  start: number;
  lifetime: number;
}

export interface WeatherServiceOptions {
  /** Half-width of the time window closed around the predicted encounter, seconds (default 90). */
  margin?: number;
  /** Time step of the prediction and of the swept hull, seconds (default 2). */
  step?: number;
  /**
   * false: the naive baseline, a zone where the cell is now, moved every `refresh` seconds (default 5).
   * Default true.
   */
  predict?: boolean;
  refresh?: number;
}

export interface CellRecord {
  id: string;
  /** When the cell's zone was published and lifted (s), and the predicted encounter time (s, null: no convoy). */
  publishedAt: number;
  liftedAt: number | null;
  encounterAt: number | null;
}

/** Centre of a cell at time t (s). */
export function cellCenter(cell: Readonly<HazardCell>, t: number): [number, number] {
  const dt = t - cell.start;
  return [cell.center[0] + cell.velocity[0] * dt, cell.center[1] + cell.velocity[1] * dt];
}

export class WeatherService {
  readonly records: CellRecord[] = [];
  private readonly plans = new Map<string, ConvoyPlan>();
  private readonly state = new Map<string, 'pending' | 'open' | 'done'>();
  private readonly refreshedAt = new Map<string, number>();

  constructor(private readonly bus: ServiceBus, readonly cells: readonly HazardCell[], private readonly options: WeatherServiceOptions = {}) {
    for (const c of cells) {
      if (!(c.radius > 0)) throw new Error(`hazard cell ${c.id}: radius must be > 0, got ${c.radius}`);
      if (!(c.lifetime > 0)) throw new Error(`hazard cell ${c.id}: lifetime must be > 0, got ${c.lifetime}`);
      this.state.set(c.id, 'pending');
    }
  }

  onConvoyPlan(plan: ConvoyPlan): void {
    if (plan.status === 'arrived' || plan.status === 'disbanded') this.plans.delete(plan.id);
    else this.plans.set(plan.id, plan);
  }

  /** Cells active at time t (s). */
  activeAt(t: number): HazardCell[] {
    return this.cells.filter((c) => t >= c.start && t < c.start + c.lifetime);
  }

  tick(): void {
    const now = this.bus.now();
    for (const cell of this.cells) {
      const s = this.state.get(cell.id);
      if (s === 'pending' && now >= cell.start) {
        const { zone, encounter } = this.predictedZone(cell, now);
        this.bus.publishNoFlyZone(zone);
        this.state.set(cell.id, 'open');
        this.refreshedAt.set(cell.id, now);
        this.records.push({ id: cell.id, publishedAt: now, liftedAt: null, encounterAt: encounter });
      } else if (s === 'open' && this.options.predict === false && now < cell.start + cell.lifetime && now - this.refreshedAt.get(cell.id)! >= (this.options.refresh ?? 5)) {
        this.bus.publishNoFlyZone(this.predictedZone(cell, now).zone);
        this.refreshedAt.set(cell.id, now);
      } else if (s === 'open' && now >= cell.start + cell.lifetime) {
        this.bus.publishNoFlyZone({ ...this.predictedZone(cell, now).zone, active: false });
        this.state.set(cell.id, 'done');
        const r = this.records.find((x) => x.id === cell.id);
        if (r) r.liftedAt = now;
      }
    }
  }

  /** The zone a cell closes: its sweep around the predicted encounter with the convoys. */
  private predictedZone(cell: HazardCell, now: number): { zone: NoFlyZone; encounter: number | null } {
    const step = this.options.step ?? 2;
    const margin = this.options.margin ?? 90;
    const end = cell.start + cell.lifetime;
    let windows: [number, number][] = [[now, this.options.predict === false ? now : end]];
    let encounter: number | null = null;
    if (this.plans.size > 0 && this.options.predict !== false) {
      windows = [];
      for (const plan of [...this.plans.values()].sort((a, b) => (a.id < b.id ? -1 : 1))) {
        const t = this.encounter(plan, cell, now, end, step);
        if (t === null) continue;
        encounter = encounter === null ? t : Math.min(encounter, t);
        windows.push([Math.max(now, t - margin), Math.min(end, t + margin)]);
      }
      if (windows.length === 0) windows = [[now, end]];
    }
    const points: [number, number][] = [];
    const sides = 16;
    // Circumscribed polygons, so the hull contains every disc.
    const R = cell.radius / Math.cos(Math.PI / sides);
    for (const [a, b] of windows) {
      for (let t = a; ; t = Math.min(b, t + step)) {
        const c = cellCenter(cell, t);
        for (let k = 0; k < sides; k++) {
          const ang = (2 * Math.PI * (k + 0.5)) / sides;
          points.push([c[0] + R * Math.cos(ang), c[1] + R * Math.sin(ang)]);
        }
        if (t >= b) break;
      }
    }
    const hull = convexHull(points);
    const origin = this.bus.origin;
    const zone: NoFlyZone = {
      id: `hazard-${cell.id}`,
      area: { kind: 'polygon', points: hull.map(([x, y]) => {
        const g = enuToGeodetic([x, y, origin.alt ?? 0], origin);
        return { lat: g.lat, lon: g.lon };
      }) },
      floor: cell.floor,
      ceiling: cell.ceiling,
      active: true,
      reason: `hazard cell ${cell.id}${encounter === null ? '' : `, closed around its predicted encounter at t=${encounter.toFixed(0)} s`}`,
      issuedBy: this.bus.ownerId,
      cell: this.motion(cell, now),
    };
    return { zone, encounter };
  }

  /** The cell as viewers draw it: where it is now (bus clock, ms as hub time live), its drift and end. */
  private motion(cell: HazardCell, now: number): HazardCellMotion {
    const [x, y] = cellCenter(cell, now);
    const g = enuToGeodetic([x, y, this.bus.origin.alt ?? 0], this.bus.origin);
    return {
      center: { lat: g.lat, lon: g.lon },
      velocity: [cell.velocity[0], cell.velocity[1], 0],
      radius: cell.radius,
      at: Math.round(now * 1000),
      until: Math.round((cell.start + cell.lifetime) * 1000),
    };
  }

  /** When the convoy's leader, flying its route at the plan's speed, is closest to the cell (s), or null. */
  private encounter(plan: ConvoyPlan, cell: HazardCell, now: number, end: number, step: number): number | null {
    const leader = this.bus.state(plan.leaderId);
    const lengths = arcLengths(plan.route);
    const total = lengths[lengths.length - 1];
    const s0 = leader ? project(plan.route, leader.position, 0, lengths) : 0;
    let best = Infinity;
    let at: number | null = null;
    for (let t = Math.max(now, cell.start); t <= end; t += step) {
      const s = s0 + plan.speed * (t - now);
      if (s > total) break;
      const p = pointAt(plan.route, s, lengths).point;
      const c = cellCenter(cell, t);
      const d = Math.hypot(p[0] - c[0], p[1] - c[1]);
      if (d < best) {
        best = d;
        at = t;
      }
    }
    return at;
  }
}
