import { FAR_RATE_HZ, REGION_CELL_M, REGION_LAYER_M, StateColumns, type AgentState } from '@cam/protocol';
import { AgentHandles } from './handles';

// Where every agent is: a uniform grid of cells (REGION_CELL_M across, REGION_LAYER_M high), keyed
// by a number, updated incrementally on each state (an agent moves from cell to cell), with the
// agent's newest state. Region subscriptions (interest.ts) are matched against cells, never against
// agents, so the cost per state does not grow with the number of regions.
//
// Everything is kept by handle (handles.ts: dense from 1, a removed agent's handle given to another
// agent after a delay, so the arrays are as long as the agents live at once plus those cooling off), in
// arrays rather than maps:
// the newest state's fields in the columns a compact frame is made of (StateColumns, written once per
// state as it arrives, so a frame for any subscriber is gathered from them by handle list), the state
// object itself (the JSON forms), its sender (by number), its cell and its far-rate slot.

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

/** Handles first held before the arrays grow (by doubling). */
const INITIAL_CAPACITY = 1024;
/** Numbered senders kept before any is let go. */
const MIN_PRUNE_AT = 1024;

export class SpatialIndex {
  /** The newest state of each agent by handle, as frames encode it (its arrays are replaced as it grows). */
  readonly columns: StateColumns;
  /** handle -> the agent's newest state; undefined when the agent is not in the index (never seen, or removed). */
  readonly states: (AgentState | undefined)[] = [];
  /**
   * handle -> the number of the connection whose state that is (it is never sent its own states
   * back; see `senderNumber`); 0 for an announcement. Replaced as the index grows.
   */
  sender = new Uint32Array(0);
  /** handle -> the agent's cell (meaningful while `states[handle]` is set); replaced as the index grows. */
  cell = new Float64Array(0);
  /** Cell changes so far (any agent): a clock for `movedAt`. */
  moves = 0;
  /** handle -> `moves` when the agent last came into a cell; replaced as the index grows. */
  movedAt = new Float64Array(0);
  /** handle -> the far-rate slot of the last state let through at the far rate. */
  private farSlot = new Float64Array(0);
  /** handle -> the batch (updateBatch) that last wrote it: finds an agent twice in one batch. */
  private batchOf = new Uint32Array(0);
  private batch = 0;
  private readonly cells = new Map<number, Set<number>>();
  private count = 0;
  /** Connection -> its number in `sender` (numbers compare cheaper than ids, and are never reused). */
  private readonly senderNumbers = new Map<string, number>();
  private nextSender = 1;
  /** Past this many numbered senders, those no agent's newest state names any more are let go. */
  private pruneAt = MIN_PRUNE_AT;
  /** Whether the last state placed goes out at the far rate too (set by `place`). */
  private lastFar = false;

  /** `handles` names agents (shared with compact frames and snapshots). */
  constructor(
    readonly handles: AgentHandles = new AgentHandles(),
    capacity = INITIAL_CAPACITY,
  ) {
    this.columns = new StateColumns(Math.max(2, capacity));
    this.resize();
  }

  /** Handles below this fit every array of the index. */
  get capacity(): number {
    return this.columns.capacity;
  }

  /**
   * Records a state; returns the agent's cell. `far` tells whether this state also goes to far
   * subscribers: the agent's first state in each 1/FAR_RATE_HZ s of hub time (`now`, ms); `handle`
   * is the agent's handle.
   */
  update(state: AgentState, sender: string, now: number, out: { far: boolean; handle: number }): number {
    const handle = this.place(state, this.numberOf(sender), farSlotAt(now));
    out.far = this.lastFar;
    out.handle = handle;
    return this.cell[handle];
  }

  /**
   * Records a batch of states of one sender: `handles[i]` is the handle of `states[i]` and `far[i]` 1
   * when it also goes out at the far rate (as `update`). Returns true when an agent is in the batch
   * more than once (so the columns hold only the last of its states).
   */
  updateBatch(states: readonly AgentState[], sender: string, now: number, handles: Uint32Array, far: Uint8Array): boolean {
    const slot = farSlotAt(now);
    const from = this.numberOf(sender);
    if (this.batch === 0xffffffff) {
      this.batchOf.fill(0);
      this.batch = 0;
    }
    const batch = ++this.batch;
    let repeats = false;
    for (let i = 0; i < states.length; i++) {
      const handle = this.place(states[i], from, slot);
      handles[i] = handle;
      far[i] = this.lastFar ? 1 : 0;
      const batchOf = this.batchOf;
      if (batchOf[handle] === batch) repeats = true;
      batchOf[handle] = batch;
    }
    return repeats;
  }

  /** An agent left: its slot is cleared (before its handle is released, which may give it to another agent). */
  remove(id: string): void {
    const handle = this.handles.get(id);
    if (handle === undefined || this.states[handle] === undefined) return;
    this.leave(this.cell[handle], handle);
    this.states[handle] = undefined;
    this.sender[handle] = 0;
    this.count--;
  }

  /** The number of a connection in `sender`; -1 when none of its states was taken in (so it matches no state). */
  senderNumber(connectionId: string): number {
    return connectionId === '' ? 0 : (this.senderNumbers.get(connectionId) ?? -1);
  }

  /** A connection that left: its number is let go (never given again: states it sent keep it). */
  dropSender(connectionId: string): void {
    this.senderNumbers.delete(connectionId);
  }

  /** Whether the agent of `handle` is in the index. */
  has(handle: number): boolean {
    return this.states[handle] !== undefined;
  }

  /** Appends to `out` the handles of the agents in a cell, except those whose newest state `connectionId` sent. */
  handlesIn(cell: number, connectionId: string, out: number[]): void {
    const set = this.cells.get(cell);
    if (!set) return;
    const own = this.senderNumber(connectionId);
    for (const handle of set) if (this.sender[handle] !== own) out.push(handle);
  }

  /** Cells that hold agents. */
  occupied(): IterableIterator<number> {
    return this.cells.keys();
  }

  get size(): number {
    return this.count;
  }

  /** Writes a state into the index; returns its handle and sets `lastFar`. */
  private place(state: AgentState, sender: number, slot: number): number {
    const handle = this.handles.of(state.id);
    if (handle >= this.columns.capacity) this.grow(handle);
    const cell = cellOf(state.position);
    if (this.states[handle] === undefined) {
      this.join(cell, handle);
      this.movedAt[handle] = ++this.moves;
      this.count++;
      this.lastFar = true;
    } else {
      const was = this.cell[handle];
      if (was !== cell) {
        this.leave(was, handle);
        this.join(cell, handle);
        this.movedAt[handle] = ++this.moves;
      }
      this.lastFar = this.farSlot[handle] !== slot;
    }
    this.cell[handle] = cell;
    this.farSlot[handle] = slot;
    this.states[handle] = state;
    this.sender[handle] = sender;
    this.columns.write(handle, state);
    return handle;
  }

  private grow(handle: number): void {
    this.columns.reserve(handle);
    this.resize();
  }

  /** Brings every per-handle array to the columns' capacity. */
  private resize(): void {
    const cap = this.columns.capacity;
    const cell = new Float64Array(cap);
    cell.set(this.cell);
    this.cell = cell;
    const movedAt = new Float64Array(cap);
    movedAt.set(this.movedAt);
    this.movedAt = movedAt;
    const farSlot = new Float64Array(cap);
    farSlot.set(this.farSlot);
    this.farSlot = farSlot;
    const batchOf = new Uint32Array(cap);
    batchOf.set(this.batchOf);
    this.batchOf = batchOf;
    const sender = new Uint32Array(cap);
    sender.set(this.sender);
    this.sender = sender;
    while (this.states.length < cap) this.states.push(undefined);
  }

  private numberOf(connectionId: string): number {
    if (connectionId === '') return 0;
    let n = this.senderNumbers.get(connectionId);
    if (n === undefined) {
      if (this.senderNumbers.size >= this.pruneAt) this.pruneSenders();
      this.senderNumbers.set(connectionId, (n = this.nextSender++));
    }
    return n;
  }

  /**
   * Lets go of the senders that no agent's newest state names (connections of other processes are
   * never dropped here): the map stays within twice the senders in use, at a cost amortized over
   * the senders added since the last pruning.
   */
  private pruneSenders(): void {
    const live = new Set<number>();
    for (let h = 0; h < this.states.length; h++) if (this.states[h] !== undefined) live.add(this.sender[h]);
    for (const [id, n] of this.senderNumbers) if (!live.has(n)) this.senderNumbers.delete(id);
    this.pruneAt = Math.max(MIN_PRUNE_AT, 2 * this.senderNumbers.size);
  }

  private join(cell: number, handle: number): void {
    let set = this.cells.get(cell);
    if (!set) this.cells.set(cell, (set = new Set()));
    set.add(handle);
  }

  private leave(cell: number, handle: number): void {
    const set = this.cells.get(cell);
    if (!set) return;
    set.delete(handle);
    if (set.size === 0) this.cells.delete(cell);
  }
}

/** The far-rate slot of hub time `now` (ms). */
function farSlotAt(now: number): number {
  return Math.floor((now * FAR_RATE_HZ) / 1000);
}
