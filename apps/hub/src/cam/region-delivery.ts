import { encodeStateFrameFromColumns, type AgentState } from '@cam/protocol';
import type { HubContext } from '../signalr/types';
import type { Clock, Timer } from '../signalr/clock';
import type { CamMetrics } from '../metrics';
import { sendClientMethod } from './client-methods';
import { FAR, type Interest, type InterestTable, type StateTopic } from './interest';
import type { SpatialIndex } from './spatial-index';

// Delivery of states to region subscribers. Each state of a publisher batch is matched, by its grid
// cell, with the cell's subscribers (InterestTable): all of them where near, only the far-rate ones
// where far. A subscriber's pending set is a mark per agent handle and the list of marked handles;
// the states themselves are not copied: the spatial index keeps the newest state of every agent, in
// columns by handle (StateColumns) and as the object. Every FLUSH_MS the pending set leaves as one
// message per subscriber (a compact frame gathered from the columns by handle list, or JSON states
// taken from the objects), so a subscriber gets a few large frames a second rather than one per
// publisher batch.
//
// What a mark stands for is "this agent's newest state", checked at the flush against what changed
// since: an agent removed is not sent (its marks are also cleared on removal); an agent whose newest
// state is now the subscriber's own is not sent; an agent that moved to a cell outside the region is
// not sent (checked only for agents that changed cells since the subscriber's previous message). A
// far-only mark sends the newest state, which is at most one state per far slot too.
//
// A slow subscriber never builds a backlog: while its previous message has not left for its
// transport (the send's receipt), its marks stay, one per agent, and the next message carries the
// newest states of those agents. So memory per subscriber is bounded by the handle count.

/** How long a state may wait for the next message to its subscribers, in ms. */
export const FLUSH_MS = 10;
/** A message carries at most this many states (the next flush sends the rest). */
export const MAX_STATES_PER_MESSAGE = 5_000;

/** A region subscriber and its pending set. */
class Subscriber {
  /** handle -> 1 + its place in `list`; 0: not pending. */
  private slot: Uint32Array;
  /** The index's `moves` when this subscriber's marks were last taken (agents moved since are checked against the region). */
  takenAt = 0;
  /** Marked handles in the order they were first marked, from `head` to `tail`; 0: unmarked since. */
  private list = new Uint32Array(64);
  private head = 0;
  private tail = 0;
  /** Handles pending. */
  size = 0;
  /** Set while a message to the subscriber has not reached its transport. */
  inFlight = false;

  constructor(
    readonly connectionId: string,
    capacity: number,
  ) {
    this.slot = new Uint32Array(capacity);
  }

  get capacity(): number {
    return this.slot.length;
  }

  reserve(capacity: number): void {
    if (capacity <= this.slot.length) return;
    const slot = new Uint32Array(capacity);
    slot.set(this.slot);
    this.slot = slot;
  }

  /** The agent of `handle` has a newer state for this subscriber. */
  mark(handle: number): void {
    if (this.slot[handle] === 0) {
      if (this.tail === this.list.length) this.makeRoom();
      this.list[this.tail++] = handle;
      this.slot[handle] = this.tail;
      this.size++;
    }
  }

  unmark(handle: number): void {
    if (handle >= this.slot.length) return;
    const at = this.slot[handle];
    if (at === 0) return;
    this.list[at - 1] = 0;
    this.slot[handle] = 0;
    this.size--;
  }

  /** Takes the oldest mark; 0 when none is left. */
  shift(): number {
    while (this.head < this.tail) {
      const handle = this.list[this.head++];
      if (handle === 0) continue;
      this.slot[handle] = 0;
      this.size--;
      return handle;
    }
    this.head = this.tail = 0;
    return 0;
  }

  /** Moves the marks to the front of the list (dropping unmarked places); doubles it when still over half full. */
  private makeRoom(): void {
    const list = this.list;
    let o = 0;
    for (let i = this.head; i < this.tail; i++) {
      const handle = list[i];
      if (handle === 0) continue;
      list[o++] = handle;
      this.slot[handle] = o;
    }
    this.head = 0;
    this.tail = o;
    if (2 * o > list.length) {
      const next = new Uint32Array(2 * list.length);
      next.set(list.subarray(0, o));
      this.list = next;
    }
  }
}

/** The subscribers listed in a cell: `near` take every state there, `far` only the far-rate ones. */
interface Targets {
  readonly near: readonly Subscriber[];
  readonly far: readonly Subscriber[];
}

const NONE: Targets = { near: [], far: [] };

export class RegionDelivery {
  private readonly subscribers = new Map<string, Subscriber>();
  /** cell -> its targets, derived from the InterestTable at `cachedVersion` (built per cell on use). */
  private readonly byCell = new Map<number, Targets>();
  /** handle -> the cell whose targets `targetsOf[handle]` holds (NaN: none), so a state of an agent that stays in its cell finds them without a lookup. */
  private cachedCell = new Float64Array(0);
  private readonly targetsOf: Targets[] = [];
  private cachedVersion = -1;
  /** Handles below this fit the per-handle arrays here and of every subscriber (the index's capacity at the last delivery). */
  private sized = 0;
  private timer: Timer | undefined;
  /** The handles of one flushed message. */
  private readonly gathered = new Uint32Array(MAX_STATES_PER_MESSAGE);

  /** Handles below this fit the per-handle arrays here and of every subscriber. */
  get capacity(): number {
    return this.sized;
  }

  constructor(
    private readonly hub: () => HubContext,
    private readonly metrics: CamMetrics,
    private readonly interest: InterestTable,
    private readonly index: SpatialIndex,
    private readonly handleSpace: number,
    private readonly clock: Clock,
  ) {}

  /**
   * States of `sender` the index has just taken in: `handles[i]` for i < count names each agent (its
   * newest state and cell are in the index) and `far[i]` is 1 when that state also goes out at the far rate.
   */
  deliver(sender: string, handles: Uint32Array, far: Uint8Array, count: number): void {
    if (this.sized < this.index.capacity) this.grow(this.index.capacity);
    if (this.cachedVersion !== this.interest.version) {
      this.byCell.clear();
      this.cachedCell.fill(Number.NaN);
      this.cachedVersion = this.interest.version;
    }
    // The sender's own subscriber (it is never sent its own states), found once per batch.
    const excluded = this.interest.get(sender) ? this.subscriberOf(sender) : undefined;
    const cells = this.index.cell;
    const cachedCell = this.cachedCell;
    const targetsOf = this.targetsOf;
    let added = false;
    for (let i = 0; i < count; i++) {
      const handle = handles[i];
      const cell = cells[handle];
      let targets: Targets;
      if (cachedCell[handle] === cell) {
        targets = targetsOf[handle];
      } else {
        targets = this.targetsAt(cell);
        cachedCell[handle] = cell;
        targetsOf[handle] = targets;
      }
      const near = targets.near;
      for (let k = 0; k < near.length; k++) {
        const subscriber = near[k];
        if (subscriber !== excluded) {
          subscriber.mark(handle);
          added = true;
        }
      }
      if (far[i] === 1) {
        const farOnly = targets.far;
        for (let k = 0; k < farOnly.length; k++) {
          const subscriber = farOnly[k];
          if (subscriber !== excluded) {
            subscriber.mark(handle);
            added = true;
          }
        }
      }
    }
    if (added) this.schedule();
  }

  private targetsAt(cell: number): Targets {
    let targets = this.byCell.get(cell);
    if (targets) return targets;
    const listed = this.interest.at(cell);
    if (!listed) {
      this.byCell.set(cell, NONE);
      return NONE;
    }
    const near: Subscriber[] = [];
    const far: Subscriber[] = [];
    for (const [connectionId, detail] of listed) (detail === FAR ? far : near).push(this.subscriberOf(connectionId));
    this.byCell.set(cell, (targets = { near, far }));
    return targets;
  }

  private subscriberOf(connectionId: string): Subscriber {
    let subscriber = this.subscribers.get(connectionId);
    if (!subscriber) this.subscribers.set(connectionId, (subscriber = new Subscriber(connectionId, this.sized)));
    return subscriber;
  }

  private grow(capacity: number): void {
    const cachedCell = new Float64Array(capacity).fill(Number.NaN);
    cachedCell.set(this.cachedCell);
    this.cachedCell = cachedCell;
    while (this.targetsOf.length < capacity) this.targetsOf.push(NONE);
    for (const s of this.subscribers.values()) s.reserve(capacity);
    this.sized = capacity;
  }

  /** The latest state of every agent in `cells` (but the connection's own), to one connection now. */
  sendLatest(connectionId: string, topics: ReadonlySet<StateTopic>, cells: readonly number[]): void {
    const handles: number[] = [];
    for (const cell of cells) this.index.handlesIn(cell, connectionId, handles);
    if (handles.length === 0) return;
    // Their pending marks would send these same states again.
    const pending = this.subscribers.get(connectionId);
    if (pending) for (const handle of handles) pending.unmark(handle);
    for (let i = 0; i < handles.length; i += MAX_STATES_PER_MESSAGE) {
      const part = Uint32Array.from(handles.slice(i, i + MAX_STATES_PER_MESSAGE));
      this.send(connectionId, topics, part, part.length);
    }
  }

  /** A connection that left (or dropped its region): nothing more is kept for it. */
  drop(connectionId: string): void {
    this.subscribers.delete(connectionId);
    // Cached targets may name it.
    this.cachedVersion = -1;
  }

  /**
   * A removed agent: its pending marks are cleared, so no state of it is sent after its removal (call
   * before its handle is released: the handle may name another agent later). A message already
   * gathered is in the connection's queue ahead of the AgentRemoved.
   */
  forget(agentId: string): void {
    const handle = this.index.handles.get(agentId);
    if (handle === undefined) return;
    for (const s of this.subscribers.values()) s.unmark(handle);
  }

  private schedule(): void {
    this.timer ??= this.clock.setTimeout(this.flush, FLUSH_MS);
  }

  private readonly flush = (): void => {
    this.timer = undefined;
    let left = false;
    for (const [connectionId, s] of this.subscribers) {
      if (s.size === 0) continue;
      if (s.inFlight) {
        left = true; // sent when the message before has left (see `sent`)
        continue;
      }
      const interest = this.interest.get(connectionId);
      if (!interest) {
        this.drop(connectionId);
        continue;
      }
      const count = this.take(s, interest);
      if (s.size > 0) left = true;
      if (count === 0) continue;
      s.inFlight = true;
      this.send(connectionId, interest.topics, this.gathered, count, (sent) => this.sent(connectionId, s, sent));
    }
    if (left) this.schedule();
  };

  /** Gathers up to MAX_STATES_PER_MESSAGE of a subscriber's marks (oldest first) that still hold; returns how many. */
  private take(s: Subscriber, interest: Interest): number {
    const out = this.gathered;
    const { states, sender, cell, movedAt } = this.index;
    // Agents that changed cells since the last take may have left the region since their mark.
    const since = s.takenAt;
    s.takenAt = this.index.moves;
    const own = this.index.senderNumber(s.connectionId);
    let n = 0;
    while (n < MAX_STATES_PER_MESSAGE) {
      const handle = s.shift();
      if (handle === 0) break;
      if (states[handle] === undefined || sender[handle] === own) continue;
      if (movedAt[handle] > since && !interest.cells.has(cell[handle])) continue;
      out[n++] = handle;
    }
    return n;
  }

  private sent(connectionId: string, s: Subscriber, sent: boolean): void {
    s.inFlight = false;
    // Not sent and no region any more: the connection is gone (a message replaced in its queue by a
    // newer one of the same agent also reports false, and the subscriber carries on).
    if (!sent && !this.interest.get(connectionId)) {
      if (this.subscribers.get(connectionId) === s) this.drop(connectionId);
      return;
    }
    if (s.size > 0) this.schedule();
  }

  /**
   * One message of the newest states of `handles[0..count-1]` in each form the connection asked for;
   * `settled` is told when the last leaves.
   */
  private send(connectionId: string, topics: ReadonlySet<StateTopic>, handles: Uint32Array, count: number, settled?: (sent: boolean) => void): void {
    const client = this.hub().clients.client(connectionId);
    const forms = (topics.has('AgentStateFrame') ? 1 : 0) + (topics.has('AgentStateBatch') ? 1 : 0) + (topics.has('AgentState') ? 1 : 0);
    // Told once: false as soon as one form is dropped, true when every form has left.
    let waiting = forms;
    const receipt = settled && ((ok: boolean) => {
      if (waiting <= 0) return;
      if (!ok) {
        waiting = 0;
        settled(false);
      } else if (--waiting === 0) settled(true);
    });
    if (forms === 0) {
      settled?.(true);
      return;
    }
    if (topics.has('AgentStateFrame')) {
      const frame = encodeStateFrameFromColumns(this.index.columns, handles, count, this.handleSpace, this.clock.now());
      sendClientMethod(client, 'AgentStateFrame', { frame }, { settled: receipt });
      this.metrics.out('AgentStateFrame', 1);
    }
    if (forms === 1 && topics.has('AgentStateFrame')) return;
    const states: AgentState[] = new Array(count);
    for (let i = 0; i < count; i++) states[i] = this.index.states[handles[i]]!;
    if (topics.has('AgentStateBatch')) {
      sendClientMethod(client, 'AgentStateBatch', { states }, { settled: receipt });
      this.metrics.out('AgentStateBatch', 1);
    }
    if (topics.has('AgentState')) {
      // One message per state, each replacing a queued older one of its agent; the receipt rides on the last.
      const last = states.length - 1;
      for (let i = 0; i < states.length; i++) {
        sendClientMethod(client, 'AgentState', states[i], { coalesceKey: `AgentState:${states[i].id}`, ...(i === last ? { settled: receipt } : {}) });
      }
      this.metrics.out('AgentState', states.length);
    }
  }
}
