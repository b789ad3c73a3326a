import { MAX_ALTITUDE_M, MAX_REGION_CELLS, MIN_ALTITUDE_M, REGION_CELL_M, REGION_LAYER_M, type Region, type TopicName } from '@cam/protocol';
import { CamError } from './errors';
import { cellKey } from './spatial-index';

// Region subscriptions by grid cell: each connection with a region is listed in every cell its
// region meets, as near (full rate) or far (FAR_RATE_HZ). Delivery looks up a cell and finds its
// subscribers, so the work per state is one lookup whatever the number of regions; changing a
// region touches only that connection's cells.

/** The state topics a connection may receive (AgentState, AgentStateBatch, AgentStateFrame). */
export type StateTopic = Extract<TopicName, 'AgentState' | 'AgentStateBatch' | 'AgentStateFrame'>;
export const STATE_TOPICS: ReadonlySet<TopicName> = new Set<TopicName>(['AgentState', 'AgentStateBatch', 'AgentStateFrame']);

export const NEAR = 0;
export const FAR = 1;
export type Detail = typeof NEAR | typeof FAR;

export interface Interest {
  readonly connectionId: string;
  topics: Set<StateTopic>;
  region: Region;
  /** cell -> level of detail. */
  cells: Map<number, Detail>;
}

/** The cells a region meets, each near or far; refuses a region of more than MAX_REGION_CELLS cells. */
export function regionCells(region: Region, what: string): Map<number, Detail> {
  let x0: number, x1: number, y0: number, y1: number, z0: number, z1: number;
  if (region.kind === 'box') {
    [x0, y0, z0] = region.min;
    [x1, y1, z1] = region.max;
  } else {
    x0 = region.center[0] - region.radius;
    x1 = region.center[0] + region.radius;
    y0 = region.center[1] - region.radius;
    y1 = region.center[1] + region.radius;
    z0 = region.floor ?? MIN_ALTITUDE_M;
    z1 = region.ceiling ?? MAX_ALTITUDE_M;
  }
  const ix0 = Math.floor(x0 / REGION_CELL_M), ix1 = Math.floor(x1 / REGION_CELL_M);
  const iy0 = Math.floor(y0 / REGION_CELL_M), iy1 = Math.floor(y1 / REGION_CELL_M);
  const iz0 = Math.floor(z0 / REGION_LAYER_M), iz1 = Math.floor(z1 / REGION_LAYER_M);
  const bound = (ix1 - ix0 + 1) * (iy1 - iy0 + 1) * (iz1 - iz0 + 1);
  if (bound > MAX_REGION_CELLS) {
    throw new CamError('invalid', `${what}: region: meets ${bound} grid cells of ${REGION_CELL_M} x ${REGION_CELL_M} x ${REGION_LAYER_M} m; at most ${MAX_REGION_CELLS} (make it smaller or narrow floor and ceiling)`);
  }
  const focus = region.focus ?? [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2];
  const near = region.fullRateWithin;
  const cells = new Map<number, Detail>();
  for (let ix = ix0; ix <= ix1; ix++) {
    const cx0 = ix * REGION_CELL_M, cx1 = cx0 + REGION_CELL_M;
    for (let iy = iy0; iy <= iy1; iy++) {
      const cy0 = iy * REGION_CELL_M, cy1 = cy0 + REGION_CELL_M;
      if (region.kind === 'circle') {
        // The cell's nearest point to the centre must be inside the circle.
        const dx = gap(region.center[0], cx0, cx1), dy = gap(region.center[1], cy0, cy1);
        if (dx * dx + dy * dy > region.radius * region.radius) continue;
      }
      for (let iz = iz0; iz <= iz1; iz++) {
        let detail: Detail = NEAR;
        if (near !== undefined) {
          const cz0 = iz * REGION_LAYER_M;
          const dx = gap(focus[0], cx0, cx1), dy = gap(focus[1], cy0, cy1), dz = gap(focus[2], cz0, cz0 + REGION_LAYER_M);
          if (dx * dx + dy * dy + dz * dz > near * near) detail = FAR;
        }
        cells.set(cellKey(ix, iy, iz), detail);
      }
    }
  }
  return cells;
}

/** Distance from v to the interval lo..hi (0 inside). */
function gap(v: number, lo: number, hi: number): number {
  return v < lo ? lo - v : v > hi ? v - hi : 0;
}

export class InterestTable {
  private readonly byConnection = new Map<string, Interest>();
  /** cell -> connection -> level of detail. */
  private readonly byCell = new Map<number, Map<string, Detail>>();
  /** Grows on every change of any region (lets delivery cache what it derives from the cells). */
  version = 0;

  get size(): number {
    return this.byConnection.size;
  }

  get(connectionId: string): Interest | undefined {
    return this.byConnection.get(connectionId);
  }

  /** Subscribers listed in a cell, with their level of detail there. */
  at(cell: number): ReadonlyMap<string, Detail> | undefined {
    return this.byCell.get(cell);
  }

  /**
   * Sets the region of a connection (its topics added to the ones it has); returns the cells it
   * did not cover before (where agents come into view).
   */
  set(connectionId: string, topics: Iterable<StateTopic>, region: Region, cells: Map<number, Detail>): number[] {
    const before = this.byConnection.get(connectionId);
    const entered: number[] = [];
    this.version++;
    if (before) {
      for (const [cell] of before.cells) if (!cells.has(cell)) this.unlist(cell, connectionId);
    }
    for (const [cell, detail] of cells) {
      if (!before?.cells.has(cell)) entered.push(cell);
      let map = this.byCell.get(cell);
      if (!map) this.byCell.set(cell, (map = new Map()));
      map.set(connectionId, detail);
    }
    const all = new Set<StateTopic>(before?.topics ?? []);
    for (const topic of topics) all.add(topic);
    this.byConnection.set(connectionId, { connectionId, topics: all, region, cells });
    return entered;
  }

  /** Takes topics out of a connection's region subscription (all of it when none are left). */
  removeTopics(connectionId: string, topics: Iterable<TopicName>): void {
    const interest = this.byConnection.get(connectionId);
    if (!interest) return;
    for (const topic of topics) interest.topics.delete(topic as StateTopic);
    if (interest.topics.size === 0) this.drop(connectionId);
  }

  drop(connectionId: string): void {
    const interest = this.byConnection.get(connectionId);
    if (!interest) return;
    this.version++;
    for (const [cell] of interest.cells) this.unlist(cell, connectionId);
    this.byConnection.delete(connectionId);
  }

  private unlist(cell: number, connectionId: string): void {
    const map = this.byCell.get(cell);
    if (!map) return;
    map.delete(connectionId);
    if (map.size === 0) this.byCell.delete(cell);
  }
}
