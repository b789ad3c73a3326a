// The previous region-delivery.ts of apps/hub/src/cam, kept unchanged (but its imports) as the baseline that
// bench/region-delivery.ts measures next to today's in the same run; nothing ships it.
import type { AgentState } from '@cam/protocol';
import { encodeStateFrameWithHandles } from './encoder';
import type { HubContext } from '../../../apps/hub/src/signalr/types';
import type { Clock, Timer } from '../../../apps/hub/src/signalr/clock';
import type { CamMetrics } from '../../../apps/hub/src/metrics';
import { sendClientMethod } from '../../../apps/hub/src/cam/client-methods';
import { FAR, type InterestTable, type StateTopic } from '../../../apps/hub/src/cam/interest';
import type { SpatialIndex } from './spatial-index';

// Delivery of states to region subscribers. Each publisher batch is cut by grid cell; each cell's
// subscribers (InterestTable) take the cell's states into their own pending set, all of them where
// near, only the far-rate ones where far. The pending sets leave every FLUSH_MS as one message per
// subscriber (a compact frame, or JSON states), so a subscriber gets a few large frames a second
// rather than one per publisher batch (a batch of random agents meets hundreds of cells: per-cell
// blocks were a few states each, and their allocation cost more than the states' encoding).
//
// A slow subscriber never builds a backlog: while its previous message has not left for its
// transport (the send's receipt), its pending set keeps only the newest state of each agent, and
// the next message carries those. So memory per subscriber is bounded by the agents in its region.

/** How long a state may wait for the next message to its subscribers, in ms. */
export const FLUSH_MS = 10;
/** A message carries at most this many states (the next flush sends the rest). */
const MAX_STATES_PER_MESSAGE = 5_000;

interface Subscriber {
  readonly connectionId: string;
  /** Agent handle -> its newest state not yet sent. */
  pending: Map<number, AgentState>;
  /** Set while a message to the subscriber has not reached its transport. */
  inFlight: boolean;
}

/** A subscriber listed in a cell: `farOnly` when it takes only the far-rate states there. */
interface Target {
  readonly subscriber: Subscriber;
  readonly farOnly: boolean;
}

export class RegionDelivery {
  private readonly subscribers = new Map<string, Subscriber>();
  /** cell -> its targets, derived from the InterestTable at `cachedVersion` (rebuilt per cell on use). */
  private readonly targets = new Map<number, readonly Target[]>();
  private cachedVersion = -1;
  private timer: Timer | undefined;

  constructor(
    private readonly hub: () => HubContext,
    private readonly metrics: CamMetrics,
    private readonly interest: InterestTable,
    private readonly handleOf: (id: string) => number,
    private readonly handleSpace: number,
    private readonly clock: Clock,
  ) {}

  /** `cells[i]` and `handles[i]` are the cell and handle of `states[i]`; `far[i]` is 1 when it also goes out at the far rate. */
  deliver(states: readonly AgentState[], sender: string, cells: Float64Array, far: Uint8Array, handles: Uint32Array): void {
    if (this.cachedVersion !== this.interest.version) {
      this.targets.clear();
      this.cachedVersion = this.interest.version;
    }
    let added = false;
    for (let i = 0; i < states.length; i++) {
      const targets = this.targetsAt(cells[i]);
      if (targets.length === 0) continue;
      const state = states[i];
      const handle = handles[i];
      const farState = far[i] === 1;
      for (let k = 0; k < targets.length; k++) {
        const target = targets[k];
        if ((target.farOnly && !farState) || target.subscriber.connectionId === sender) continue;
        target.subscriber.pending.set(handle, state);
        added = true;
      }
    }
    if (added) this.schedule();
  }

  private targetsAt(cell: number): readonly Target[] {
    let targets = this.targets.get(cell);
    if (targets) return targets;
    const listed = this.interest.at(cell);
    const built: Target[] = [];
    if (listed) {
      for (const [connectionId, detail] of listed) {
        let subscriber = this.subscribers.get(connectionId);
        if (!subscriber) this.subscribers.set(connectionId, (subscriber = { connectionId, pending: new Map(), inFlight: false }));
        built.push({ subscriber, farOnly: detail === FAR });
      }
    }
    this.targets.set(cell, (targets = built));
    return targets;
  }

  /** The latest state of every agent in `cells` (but the connection's own), to one connection now. */
  sendLatest(connectionId: string, topics: ReadonlySet<StateTopic>, cells: readonly number[], index: SpatialIndex): void {
    const states: AgentState[] = [];
    for (const cell of cells) index.statesIn(cell, connectionId, states);
    if (states.length === 0) return;
    const handles = states.map((s) => this.handleOf(s.id));
    // Pending older states of these agents must not follow their latest ones.
    const pending = this.subscribers.get(connectionId)?.pending;
    if (pending) {
      for (let i = 0; i < states.length; i++) {
        const older = pending.get(handles[i]);
        if (older && older.seq <= states[i].seq) pending.delete(handles[i]);
      }
    }
    for (let i = 0; i < states.length; i += MAX_STATES_PER_MESSAGE) {
      this.send(connectionId, topics, states.slice(i, i + MAX_STATES_PER_MESSAGE), handles.slice(i, i + MAX_STATES_PER_MESSAGE));
    }
  }

  /** A connection that left (or dropped its region): nothing more is kept for it. */
  drop(connectionId: string): void {
    this.subscribers.delete(connectionId);
    // Cached targets may name it.
    this.cachedVersion = -1;
  }

  /** A removed agent: its pending states are not sent after its removal. */
  forget(agentId: string): void {
    const handle = this.handleOf(agentId);
    for (const s of this.subscribers.values()) s.pending.delete(handle);
  }

  private schedule(): void {
    this.timer ??= this.clock.setTimeout(this.flush, FLUSH_MS);
  }

  private readonly flush = (): void => {
    this.timer = undefined;
    let left = false;
    for (const [connectionId, s] of this.subscribers) {
      if (s.pending.size === 0) continue;
      if (s.inFlight) {
        left = true; // sent when the message before has left (see `sent`)
        continue;
      }
      const interest = this.interest.get(connectionId);
      if (!interest) {
        this.drop(connectionId);
        continue;
      }
      const { states, handles } = take(s, MAX_STATES_PER_MESSAGE);
      if (s.pending.size > 0) left = true;
      s.inFlight = true;
      this.send(connectionId, interest.topics, states, handles, (sent) => this.sent(connectionId, s, sent));
    }
    if (left) this.schedule();
  };

  private sent(connectionId: string, s: Subscriber, sent: boolean): void {
    s.inFlight = false;
    // Not sent and no region any more: the connection is gone (a message replaced in its queue by a
    // newer one of the same agent also reports false, and the subscriber carries on).
    if (!sent && !this.interest.get(connectionId)) {
      if (this.subscribers.get(connectionId) === s) this.drop(connectionId);
      return;
    }
    if (s.pending.size > 0) this.schedule();
  }

  /** One message of `states` in each form the connection asked for; `settled` is told when the last leaves. */
  private send(connectionId: string, topics: ReadonlySet<StateTopic>, states: AgentState[], handles: ArrayLike<number>, settled?: (sent: boolean) => void): void {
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
      const frame = encodeStateFrameWithHandles(states, handles, this.handleSpace, this.clock.now());
      sendClientMethod(client, 'AgentStateFrame', { frame }, { settled: receipt });
      this.metrics.out('AgentStateFrame', 1);
    }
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

/** Takes up to `max` pending states (oldest first) with their handles; the rest stay pending. */
function take(s: Subscriber, max: number): { states: AgentState[]; handles: number[] } {
  const states: AgentState[] = [];
  const handles: number[] = [];
  if (s.pending.size <= max) {
    // All of them: a fresh map is cheaper than deleting every entry.
    for (const [handle, state] of s.pending) {
      handles.push(handle);
      states.push(state);
    }
    s.pending = new Map();
    return { states, handles };
  }
  for (const [handle, state] of s.pending) {
    handles.push(handle);
    states.push(state);
    s.pending.delete(handle);
    if (states.length === max) break;
  }
  return { states, handles };
}
