// The previous spatial-index.ts of apps/hub/src/cam, kept unchanged (but its imports) as the baseline that
// bench/region-delivery.ts measures next to today's in the same run; nothing ships it.
import { FAR_RATE_HZ, REGION_CELL_M, REGION_LAYER_M, type AgentState } from '@cam/protocol';

// Where every agent is: a uniform grid of cells (REGION_CELL_M across, REGION_LAYER_M high), keyed
// by a number, updated incrementally on each state (an agent moves from cell to cell), with the
// agent's latest state. Region subscriptions (interest.ts) are matched against cells, never against
// agents, so the cost per state does not grow with the number of regions.

const OFFSET_XY = 1024;
const SPAN_XY = 2048;
const OFFSET_Z = 8;
const SPAN_Z = 1024;

export function cellIndex(x: number, y: number, z: number): [number, number, number] {
  return [Math.floor(x / REGION_CELL_M), Math.floor(y / REGION_CELL_M), Math.floor(z / REGION_LAYER_M)];
}

/** The key of cell (ix, iy, iz); positions within the protocol's limits always fit. */
export function cellKey(ix: number, iy: number, iz: number): number {
  return ((ix + OFFSET_XY) * SPAN_XY + (iy + OFFSET_XY)) * SPAN_Z + (iz + OFFSET_Z);
}

export function cellOf(position: readonly number[]): number {
  return cellKey(Math.floor(position[0] / REGION_CELL_M), Math.floor(position[1] / REGION_CELL_M), Math.floor(position[2] / REGION_LAYER_M));
}

interface Placed {
  cell: number;
  state: AgentState;
  /** The connection whose state this is (it is never sent its own states back). */
  sender: string;
  /** The far-rate slot of the last state let through at the far rate. */
  farSlot: number;
  /** The agent's compact-frame handle, found once (not per state). */
  readonly handle: number;
}

export class SpatialIndex {
  private readonly agents = new Map<string, Placed>();
  private readonly cells = new Map<number, Set<string>>();

  /** `handleOf` names agents in compact frames (handles.ts); asked once per agent. */
  constructor(private readonly handleOf: (id: string) => number = () => 0) {}

  /**
   * Records a state; returns the agent's cell. `far` tells whether this state also goes to far
   * subscribers: the agent's first state in each 1/FAR_RATE_HZ s of hub time (`now`, ms); `handle`
   * is the agent's handle.
   */
  update(state: AgentState, sender: string, now: number, out: { far: boolean; handle: number }): number {
    const cell = cellOf(state.position);
    const slot = Math.floor((now * FAR_RATE_HZ) / 1000);
    const placed = this.agents.get(state.id);
    if (!placed) {
      const handle = this.handleOf(state.id);
      this.agents.set(state.id, { cell, state, sender, farSlot: slot, handle });
      this.join(cell, state.id);
      out.far = true;
      out.handle = handle;
      return cell;
    }
    out.handle = placed.handle;
    if (placed.cell !== cell) {
      this.leave(placed.cell, state.id);
      this.join(cell, state.id);
      placed.cell = cell;
    }
    placed.state = state;
    placed.sender = sender;
    out.far = placed.farSlot !== slot;
    placed.farSlot = slot;
    return cell;
  }

  remove(id: string): void {
    const placed = this.agents.get(id);
    if (!placed) return;
    this.agents.delete(id);
    this.leave(placed.cell, id);
  }

  /** Latest states of the agents in a cell, except those `connectionId` sent. */
  statesIn(cell: number, connectionId: string, out: AgentState[]): void {
    const ids = this.cells.get(cell);
    if (!ids) return;
    for (const id of ids) {
      const placed = this.agents.get(id)!;
      if (placed.sender !== connectionId) out.push(placed.state);
    }
  }

  /** Cells that hold agents. */
  occupied(): IterableIterator<number> {
    return this.cells.keys();
  }

  get size(): number {
    return this.agents.size;
  }

  private join(cell: number, id: string): void {
    let set = this.cells.get(cell);
    if (!set) this.cells.set(cell, (set = new Set()));
    set.add(id);
  }

  private leave(cell: number, id: string): void {
    const set = this.cells.get(cell);
    if (!set) return;
    set.delete(id);
    if (set.size === 0) this.cells.delete(cell);
  }
}
