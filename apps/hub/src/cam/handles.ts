import { randomInt } from 'node:crypto';
import { systemClock, type Clock } from '../signalr/clock';

// Numeric handles for agent ids, named in compact state frames. A handle names one agent from its
// announcement until its removal; then it cools off for HANDLE_REUSE_DELAY_MS of hub time and may be
// given to another agent, oldest released first. So a client that announces and removes agents with
// fresh ids in a loop holds at most its live agents plus the handles released within one delay: the
// handle table, and every per-handle array sized by `end` (the spatial index, region delivery, the
// subscribers' handle -> id tables), stay within that instead of growing with every id ever seen.
//
// Why a delay: a message naming a handle may be built before a removal and reach a client after it
// (a snapshot is read from the store asynchronously and names handles afterwards; a queued compact
// frame is replaced in place by a newer one). The delay, far longer than a snapshot build, keeps
// such a message from naming a handle that meanwhile went to another agent; a build under way also
// pins every handle released since it began (`pin`), however long it takes, and so does each
// snapshot caller until its bytes of the snapshot exist and its Completion is queued (hub.ts).
// LocalFanout keys its coalescible frames by the delay's period, so a frame built after a reuse never
// takes the place of a queued one built before it (local-fanout.ts).
//
// Only an announcement gives a handle released by another agent (`announced`), and the hub sends the
// announcement, which carries the handle, before any frame naming it: a client maps the handle to the
// new agent first. States and snapshots of an id without a handle get a handle never given before.
// `space` names this numbering: a restarted process (or another hub of a cluster) numbers under another.

/** Hub time a released handle waits before it is given to another agent, in ms (docs/protocol.md, "Handles.", states it). */
export const HANDLE_REUSE_DELAY_MS = 10_000;

export interface AgentHandlesOptions {
  /** Hub time for the reuse delay; the system clock by default. */
  clock?: Clock;
  /** Default HANDLE_REUSE_DELAY_MS. */
  reuseDelayMs?: number;
}

/** A released handle, waiting out the delay or for an announcement to take it. */
interface Cooling {
  readonly id: string;
  readonly handle: number;
  /** Hub time of the release. */
  readonly at: number;
  /** Releases before this one (ordered, so pins compare by it). */
  readonly seq: number;
}

export class AgentHandles {
  readonly space: number;
  readonly reuseDelayMs: number;
  private readonly clock: Clock;
  /** Ids of agents in the world (as this process knows it) -> their handle. */
  private readonly byId = new Map<string, number>();
  /**
   * Released handles, oldest first, from `head`: the removals of the last delay, plus older ones no
   * announcement took yet (each a handle nobody holds, so never more than `end`). `end` grows only when
   * no released handle may be given, so both stay within the peak of live agents plus the removals of
   * one delay (plus those released while a snapshot pinned them).
   */
  private queue: (Cooling | undefined)[] = [];
  private head = 0;
  /** Removed id -> its newest cooling entry (an id may be removed, announced and removed again). */
  private readonly removedIds = new Map<string, Cooling>();
  private releases = 0;
  /** Releases counted when each pin began -> how many pins began then (keys in insertion order, ascending). */
  private readonly pins = new Map<number, number>();
  private next = 1;

  constructor(space = randomInt(1, 2 ** 32 - 1), options: AgentHandlesOptions = {}) {
    this.space = space >>> 0;
    this.clock = options.clock ?? systemClock;
    const delay = options.reuseDelayMs ?? HANDLE_REUSE_DELAY_MS;
    if (!Number.isFinite(delay) || delay <= 0) throw new RangeError(`AgentHandles: reuseDelayMs must be a number of ms > 0, got ${delay}`);
    this.reuseDelayMs = delay;
  }

  /**
   * The handle of an announced agent: its own if it has one, else the oldest released handle whose
   * delay is over (and no build under way pinned it), else a new one. The caller sends the
   * announcement naming it before any frame.
   */
  announced(id: string): number {
    const held = this.byId.get(id);
    if (held !== undefined) return held;
    const handle = this.reusable() ?? this.next++;
    this.byId.set(id, handle);
    return handle;
  }

  /** The handle of an agent id, given now if it has none: always one never given before (see `announced`). */
  of(id: string): number {
    let handle = this.byId.get(id);
    if (handle === undefined) {
      handle = this.next++;
      this.byId.set(id, handle);
    }
    return handle;
  }

  /** The handle of an agent in the world, if it has one (none is given). */
  get(id: string): number | undefined {
    return this.byId.get(id);
  }

  /**
   * The handle an id has or had: also that of a removed agent while its handle cools off and nobody
   * took it (a snapshot read before the removal names the agent by it). None is given or held.
   */
  peek(id: string): number | undefined {
    return this.byId.get(id) ?? this.removedIds.get(id)?.handle;
  }

  /** Whether an id was removed and not announced since, while its handle cools off: its late states are dropped. */
  removed(id: string): boolean {
    return this.removedIds.has(id) && !this.byId.has(id);
  }

  /**
   * An agent left the world: its handle cools off, then may go to another agent. Clear whatever is
   * kept by the handle (the index, pending marks) before.
   */
  release(id: string): void {
    const handle = this.byId.get(id);
    if (handle === undefined) return;
    this.byId.delete(id);
    const entry: Cooling = { id, handle, at: this.clock.now(), seq: ++this.releases };
    this.queue.push(entry);
    this.removedIds.set(id, entry);
  }

  /**
   * Holds back the reuse of every handle released from now until the returned function is called
   * (once): for a snapshot build, which names the agents it read, removed since or not.
   */
  pin(): () => void {
    const at = this.releases;
    this.pins.set(at, (this.pins.get(at) ?? 0) + 1);
    let done = false;
    return () => {
      if (done) return;
      done = true;
      const n = this.pins.get(at)! - 1;
      if (n === 0) this.pins.delete(at);
      else this.pins.set(at, n);
    };
  }

  /** The ids that hold a handle (agents this process knows in the world). */
  heldIds(): IterableIterator<string> {
    return this.byId.keys();
  }

  /** One more than the highest handle given: every handle is below it. */
  get end(): number {
    return this.next;
  }

  /** How many agents hold a handle. */
  get size(): number {
    return this.byId.size;
  }

  /** Pins not ended yet (snapshot builds and callers whose snapshot is not encoded yet). */
  get pinned(): number {
    let n = 0;
    for (const count of this.pins.values()) n += count;
    return n;
  }

  /** Released handles nobody took yet. */
  get cooling(): number {
    return this.queue.length - this.head;
  }

  /** Takes the oldest released handle if it may be given again. */
  private reusable(): number | undefined {
    if (this.head === this.queue.length) return undefined;
    const oldest = this.queue[this.head]!;
    if (this.clock.now() - oldest.at < this.reuseDelayMs) return undefined;
    // The oldest pin began after this many releases: a handle released later may be named by its build.
    const pinned = this.pins.keys().next();
    if (!pinned.done && oldest.seq > pinned.value) return undefined;
    this.queue[this.head++] = undefined;
    if (this.head === this.queue.length) {
      this.queue = [];
      this.head = 0;
    } else if (this.head >= 1024 && 2 * this.head >= this.queue.length) {
      this.queue = this.queue.slice(this.head);
      this.head = 0;
    }
    if (this.removedIds.get(oldest.id) === oldest) this.removedIds.delete(oldest.id);
    return oldest.handle;
  }
}
