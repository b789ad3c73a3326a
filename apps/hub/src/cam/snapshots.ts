import type { AgentAnnouncement, AgentSnapshot, AgentState, WorldSnapshot } from '@cam/protocol';
import type { Clock, Timer } from '../signalr/clock';
import { PreEncoded } from '../signalr/pre-encoded';
import { snapshotOf } from './agent-snapshot';
import type { AgentHandles } from './handles';
import type { AgentRecord, WorldStore } from './store';

// Snapshots of the whole world, built and encoded once for many callers.
//
// Every caller gets a snapshot whose reading of the store started after its call arrived, so a
// snapshot is never older than the call (a GetSnapshot sees what its caller did and saw before it; a
// Subscribe's snapshot sees everything its subscription did not deliver live). Callers share builds:
// whoever asks while a build is waiting to start joins it. Two builds start at least `intervalMs`
// apart, so under any load the world is read and serialized at most once per interval (per protocol),
// and a caller waits at most one interval plus one build for its snapshot.
//
// Snapshots narrowed to some agents (Subscribe with agentIds) are not shared: each is built for its
// caller (it is as large as its subscription, which the subscription quota bounds).

/** The hub process's default pacing (CAM_SNAPSHOT_INTERVAL_MS). */
export const DEFAULT_SNAPSHOT_INTERVAL_MS = 200;
export const SNAPSHOT_INTERVAL_ENV = 'CAM_SNAPSHOT_INTERVAL_MS';
/** The name of the one-snapshot-in-flight limit, in its refusal and in cam_quota_refusals_total (fixed at 1). */
export const SNAPSHOTS_IN_FLIGHT = 'snapshotsInFlightPerConnection';
/** Highest accepted interval: callers wait up to this long for their snapshot under load. */
export const MAX_SNAPSHOT_INTERVAL_MS = 10_000;

/** CAM_SNAPSHOT_INTERVAL_MS: an integer of milliseconds, 0 (builds start back to back) to 10,000. */
export function snapshotIntervalFromEnv(raw: string | undefined): number | undefined {
  if (raw === undefined || raw === '') return undefined;
  const ms = Number(raw);
  if (!Number.isInteger(ms) || ms < 0 || ms > MAX_SNAPSHOT_INTERVAL_MS) {
    throw new RangeError(`${SNAPSHOT_INTERVAL_ENV} must be an integer of milliseconds from 0 to ${MAX_SNAPSHOT_INTERVAL_MS}, got '${raw}'`);
  }
  return ms;
}

/**
 * A snapshot as the hub sends it: encoded at most once per hub protocol, each agent in it a PreEncoded
 * of its own (decodes to a WorldSnapshot; `decodesTo` only carries that type).
 */
export type SharedSnapshot = PreEncoded & { readonly decodesTo?: WorldSnapshot };

/**
 * Builds snapshots (agents restricted to `agentIds` when given) at hub time `now()`. Each agent's
 * entry is encoded once per protocol for as long as the agent is unchanged: kept per record (the
 * memory store keeps a record object until the agent's owner, command or home changes, and a new
 * state changes the record's `state` in place), and used again only while the record still holds the
 * state and state time it was built from. So a snapshot of a world where most agents stand still
 * re-encodes only the ones that moved, and never shows an older state than the store has (a store
 * that reads fresh objects each time encodes them all).
 */
export function snapshotBuilder(store: WorldStore, now: () => number, handles?: AgentHandles): (agentIds?: readonly string[]) => Promise<SharedSnapshot> {
  const entries = new WeakMap<AgentRecord, KeptEntry>();
  const entryOf = (record: AgentRecord): PreEncoded => {
    let kept = entries.get(record);
    if (kept === undefined) {
      // An agent's handle does not change while it is in the world, so it is part of the kept
      // announcement. An agent removed while the store was read keeps the handle it had (cooling off,
      // pinned by the build): giving it a new one would hold that forever. An id with none at all (a
      // record from before this process started) gets one never given before.
      const id = record.announcement.id;
      const handle = handles ? (handles.peek(id) ?? handles.of(id)) : undefined;
      const announcement = handle === undefined ? record.announcement : { ...record.announcement, handle };
      kept = { state: record.state, stateAt: record.stateAt, announcement, handle, entry: new PreEncoded(entryValue(record, announcement, handle)) };
      entries.set(record, kept);
    } else if (kept.state !== record.state || kept.stateAt !== record.stateAt) {
      // A newer state in the same record (nothing else of a record changes).
      kept.state = record.state;
      kept.stateAt = record.stateAt;
      kept.entry = new PreEncoded(entryValue(record, kept.announcement, kept.handle));
    }
    return kept.entry;
  };
  return async (agentIds) => {
    // From before the read until the handles are named: no handle released meanwhile goes to another agent.
    const unpin = handles?.pin();
    try {
      const contents = await store.contents(agentIds ? new Set(agentIds) : undefined);
      return new PreEncoded({
        world: store.world,
        hubTime: now(),
        agents: contents.agents.map(entryOf),
        ...(handles ? { handleSpace: handles.space } : {}),
        zones: contents.zones,
        convoys: contents.convoys,
        operations: contents.operations,
      }) as SharedSnapshot;
    } finally {
      unpin?.();
    }
  };
}

/** One agent's encoded entry, with the state it was built from. */
interface KeptEntry {
  state: AgentState;
  stateAt: number | undefined;
  readonly announcement: AgentAnnouncement;
  readonly handle: number | undefined;
  entry: PreEncoded;
}

/** An agent's snapshot entry: snapshotOf(record) with the epoch, and with handles the handle (in the announcement too). */
function entryValue(record: AgentRecord, announcement: AgentAnnouncement, handle: number | undefined): AgentSnapshot & { epoch: number; handle?: number } {
  // snapshotOf gives a new object: completed here rather than copied (key order as before: epoch, then handle).
  const value = snapshotOf(record) as AgentSnapshot & { epoch: number; handle?: number };
  value.announcement = announcement;
  value.epoch = record.epoch;
  if (handle !== undefined) value.handle = handle;
  return value;
}

interface Waiting {
  readonly promise: Promise<SharedSnapshot>;
  resolve(snapshot: SharedSnapshot): void;
  reject(error: unknown): void;
  callers: number;
  timer?: Timer;
}

export class SnapshotCache {
  private lastStart = Number.NEGATIVE_INFINITY;
  private running: Promise<unknown> | undefined;
  /** The build the next callers join: not started yet, so it reads the store after their calls. */
  private next: Waiting | undefined;
  /** Full-world builds started so far. */
  builds = 0;

  constructor(
    private readonly build: () => Promise<SharedSnapshot>,
    private readonly clock: Clock,
    readonly intervalMs: number,
  ) {}

  /** Callers waiting for a build that has not started yet. */
  get waiting(): number {
    return this.next?.callers ?? 0;
  }

  /** A snapshot of the whole world whose build starts after this call; shared with everyone who joins it. */
  get(): Promise<SharedSnapshot> {
    if (!this.next) {
      let resolve!: (s: SharedSnapshot) => void;
      let reject!: (e: unknown) => void;
      const promise = new Promise<SharedSnapshot>((res, rej) => {
        resolve = res;
        reject = rej;
      });
      this.next = { promise, resolve, reject, callers: 1 };
      const asked = this.next.promise;
      this.schedule(); // may start it at once
      return asked;
    }
    this.next.callers++;
    return this.next.promise;
  }

  private schedule(): void {
    const next = this.next;
    if (!next || next.timer || this.running) return;
    const wait = this.lastStart + this.intervalMs - this.clock.now();
    if (wait > 0) {
      next.timer = this.clock.setTimeout(() => {
        next.timer = undefined;
        this.schedule();
      }, wait);
      return;
    }
    this.start(next);
  }

  private start(batch: Waiting): void {
    this.next = undefined;
    this.lastStart = this.clock.now();
    this.builds++;
    const run = this.build();
    this.running = run;
    run.then(batch.resolve, batch.reject).finally(() => {
      this.running = undefined;
      // Whoever came during this build waits for the next, which may be due already.
      this.schedule();
    });
  }
}

/**
 * At most one snapshot in flight per connection: from the call until its Completion was handed to the
 * socket. A GetSnapshot past it is refused (`tryBegin` gives undefined); a Subscribe waits its turn
 * (`begin`), holding its connection's invocation slot meanwhile, so its next calls queue behind it in
 * the SignalR layer's bounded inbound queue.
 */
export class SnapshotFlights {
  private readonly busy = new Map<string, { done: Promise<void>; release: () => void }>();

  /** Takes the connection's slot, or undefined when a snapshot is in flight. The result releases it (once). */
  tryBegin(connectionId: string): (() => void) | undefined {
    if (this.busy.has(connectionId)) return undefined;
    let release!: () => void;
    const done = new Promise<void>((resolve) => (release = resolve));
    const entry = {
      done,
      release: () => {
        if (this.busy.get(connectionId) === entry) this.busy.delete(connectionId);
        release();
      },
    };
    this.busy.set(connectionId, entry);
    return entry.release;
  }

  /** Takes the slot once the snapshot in flight (if any) has left. */
  async begin(connectionId: string): Promise<() => void> {
    for (;;) {
      const release = this.tryBegin(connectionId);
      if (release) return release;
      await this.busy.get(connectionId)!.done;
    }
  }

  inFlight(connectionId: string): boolean {
    return this.busy.has(connectionId);
  }

  /** The connection closed: whatever it had in flight will never leave. */
  dropConnection(connectionId: string): void {
    this.busy.get(connectionId)?.release();
  }
}
