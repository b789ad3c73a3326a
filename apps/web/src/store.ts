import type { AgentAnnouncement, AgentState, Command, FlightMode, OwnerKind, VehicleType } from '@cam/protocol';
import type { StateFrame } from '@cam/client';
import { Track, type Sample } from './interpolation';

// Every agent this tab knows, its own and everyone else's: identity, owner, the latest state and
// the track the renderer samples. Plain data; the network and the worker feed it.

/** Remote agents are drawn this far in the past: one 10 Hz update plus jitter. */
export const REMOTE_DELAY_MS = 120;
/** Own agents come from the worker at ~30 Hz over postMessage. */
export const OWN_DELAY_MS = 50;
/**
 * An agent with no state for this long is no longer live: it is outside the region this tab asks
 * states for (inside it, states come at 10 Hz near the focus and at least 1 Hz beyond), or the hub
 * is away. Three far-ring periods, so a late 1 Hz state does not make an agent flicker.
 */
export const STALE_MS = 3_000;

export interface AgentRecord {
  id: string;
  type: VehicleType;
  name: string;
  ownerId: string;
  ownerKind: OwnerKind;
  owned: boolean;
  epoch: number;
  mode: FlightMode;
  state: AgentState;
  announcement: AgentAnnouncement;
  command?: Command;
  track: Track;
  /** Made up inside this tab (benchmarks), never from the hub: a world snapshot leaves it alone. */
  local?: boolean;
  /** Bumped when anything drawn from the record other than its pose changes (owner, selection). */
  version: number;
  /** Local time (ms) this tab last took in a state or announcement of the agent. */
  receivedAt: number;
}

export type StoreEvent =
  | { kind: 'added'; record: AgentRecord }
  | { kind: 'removed'; record: AgentRecord; reason: string }
  | { kind: 'owner'; record: AgentRecord; previousOwnerId: string; reason: string };

export function sampleOf(state: AgentState): Sample {
  return {
    t: state.t,
    p: [state.position[0], state.position[1], state.position[2]],
    v: [state.velocity[0], state.velocity[1], state.velocity[2]],
    a: [state.attitude[0], state.attitude[1], state.attitude[2]],
  };
}

export class AgentStore {
  private readonly records = new Map<string, AgentRecord>();
  private readonly listeners = new Set<(e: StoreEvent) => void>();
  /** Records whose state object this store made, so frames may write into it. */
  private readonly ownStates = new WeakSet<AgentState>();
  /** Bumped on add, remove and owner change: lets views rebuild lists only when needed. */
  membership = 0;
  /** Records whose state, track or drawn attributes changed since the drawer last drained them. */
  private readonly touched = new Set<AgentRecord>();

  /** `staleAfterMs`: how long without a state before an agent is drawn as not live (Infinity: never, as in a replay). */
  constructor(
    readonly ownerId: string,
    readonly staleAfterMs = STALE_MS,
  ) {}

  /**
   * Notes that a record changed at local time `nowMs` (a state, a new track, its owner): the drawer
   * rewrites only touched agents and those still interpolating. The store's own methods call it;
   * code that pushes to a record's track directly (the worker's frames, the replay) must too.
   */
  touch(record: AgentRecord, nowMs: number): void {
    record.receivedAt = nowMs;
    this.touched.add(record);
  }

  /** Hands every record touched since the last call to `fn` (once each), then forgets them. */
  drainTouched(fn: (record: AgentRecord) => void): void {
    for (const r of this.touched) fn(r);
    this.touched.clear();
  }

  on(listener: (e: StoreEvent) => void): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  private emit(e: StoreEvent): void {
    for (const l of this.listeners) l(e);
  }

  get size(): number {
    return this.records.size;
  }

  get(id: string): AgentRecord | undefined {
    return this.records.get(id);
  }

  all(): IterableIterator<AgentRecord> {
    return this.records.values();
  }

  /** Adds or refreshes an agent from its announcement (or a snapshot entry). */
  announce(a: AgentAnnouncement, epoch: number, nowMs: number, state: AgentState = a.state, command?: Command): AgentRecord {
    const owned = a.ownerId === this.ownerId;
    const existing = this.records.get(a.id);
    if (existing) {
      const ownerChanged = existing.ownerId !== a.ownerId;
      const previous = existing.ownerId;
      Object.assign(existing, { type: a.type, name: a.name, ownerId: a.ownerId, ownerKind: a.ownerKind, owned, announcement: a, epoch: Math.max(existing.epoch, epoch) });
      if (command) existing.command = command;
      if (!owned) this.applyState(state, nowMs);
      existing.version++;
      this.touch(existing, nowMs);
      if (ownerChanged) {
        this.membership++;
        this.emit({ kind: 'owner', record: existing, previousOwnerId: previous, reason: 'announced' });
      }
      return existing;
    }
    const record: AgentRecord = {
      id: a.id,
      type: a.type,
      name: a.name,
      ownerId: a.ownerId,
      ownerKind: a.ownerKind,
      owned,
      epoch,
      mode: state.mode,
      state,
      announcement: a,
      command,
      track: new Track(owned ? OWN_DELAY_MS : REMOTE_DELAY_MS),
      version: 0,
      receivedAt: nowMs,
    };
    record.track.push(sampleOf(state), nowMs);
    this.records.set(a.id, record);
    this.touched.add(record);
    this.membership++;
    this.emit({ kind: 'added', record });
    return record;
  }

  /** A state from the hub (remote agents) or from the worker (own agents). Unknown ids are ignored. */
  applyState(state: AgentState, nowMs: number): AgentRecord | undefined {
    const record = this.records.get(state.id);
    if (!record) return undefined;
    if (state.seq < record.state.seq && state.t >= record.state.t - 1) return record; // stale duplicate
    record.state = state;
    if (record.mode !== state.mode) {
      record.mode = state.mode;
      record.version++;
    }
    record.track.push(sampleOf(state), nowMs);
    this.touch(record, nowMs);
    return record;
  }

  /**
   * State i of a compact frame for a remote agent: the record's own state object and its track are
   * updated in place, so a frame of any size makes no object per state.
   */
  applyFrameState(frame: StateFrame, i: number, nowMs: number): AgentRecord | undefined {
    const id = frame.idOf(i);
    const record = id === undefined ? undefined : this.records.get(id);
    if (!record || record.owned) return undefined;
    const seq = frame.seq[i];
    const t = frame.t[i];
    if (seq < record.state.seq && t >= record.state.t - 1) return record; // stale duplicate
    if (!this.ownStates.has(record.state)) {
      // One copy per agent (the first state may be shared with its announcement), then written in place.
      record.state = { ...record.state, position: [0, 0, 0], velocity: [0, 0, 0], attitude: [0, 0, 0] };
      this.ownStates.add(record.state);
    }
    const s = record.state;
    const k = 3 * i;
    s.seq = seq;
    s.t = t;
    for (let j = 0; j < 3; j++) {
      s.position[j] = frame.position[k + j];
      s.velocity[j] = frame.velocity[k + j];
      s.attitude[j] = frame.attitude[k + j];
    }
    const mode = frame.modeOf(i);
    s.mode = mode;
    if (record.mode !== mode) {
      record.mode = mode;
      record.version++;
    }
    record.track.pushColumns(t, frame.position, frame.velocity, frame.attitude, i, nowMs);
    this.touch(record, nowMs);
    return record;
  }

  setOwner(id: string, ownerId: string, ownerKind: OwnerKind, epoch: number, reason: string): AgentRecord | undefined {
    const record = this.records.get(id);
    if (!record) return undefined;
    if (epoch < record.epoch) return record; // an older change arriving late
    const previous = record.ownerId;
    const owned = ownerId === this.ownerId;
    const wasOwned = record.owned;
    Object.assign(record, { ownerId, ownerKind, owned, epoch });
    record.announcement = { ...record.announcement, ownerId, ownerKind, epoch };
    if (owned !== wasOwned) record.track = new Track(owned ? OWN_DELAY_MS : REMOTE_DELAY_MS);
    const now = performance.now();
    record.track.push(sampleOf(record.state), now);
    record.version++;
    this.touch(record, now);
    this.membership++;
    this.emit({ kind: 'owner', record, previousOwnerId: previous, reason });
    return record;
  }

  remove(id: string, reason: string): AgentRecord | undefined {
    const record = this.records.get(id);
    if (!record) return undefined;
    this.records.delete(id);
    this.touched.delete(record);
    this.membership++;
    this.emit({ kind: 'removed', record, reason });
    return record;
  }

  /** Drops every remote agent (before a fresh world snapshot is applied). */
  clearRemote(keep: (r: AgentRecord) => boolean): AgentRecord[] {
    const dropped: AgentRecord[] = [];
    for (const r of this.records.values()) {
      if (!keep(r)) {
        this.records.delete(r.id);
        this.touched.delete(r);
        dropped.push(r);
      }
    }
    if (dropped.length > 0) this.membership++;
    return dropped;
  }
}
