import type { AgentState } from '@cam/protocol';

// Collects the states published during one turn of the event loop and sends them as few
// PublishStates batches: the newest state per agent wins, batches hold at most `maxBatch` states
// (1,000 states are about 200 KB of JSON, well inside the hub's 1 MiB message limit, and short
// enough not to hold up other messages of the connection).
//
// Flow control (with `confirm`): PublishStates has no answer, so after sending, the batcher sends a
// fence (`confirm`, a cheap call such as Time); the hub runs one connection's calls in order, so its
// answer means every batch before it was taken in. With `window` batches sent and not confirmed,
// new states wait here, newest per agent, instead of queueing in the socket: a hub that falls behind
// gets the newest states a little later, never a backlog of old ones.

export const MAX_BATCH = 1_000;
/** Batches sent and not yet confirmed before new states wait (about 4,000 states in flight). */
export const MAX_UNCONFIRMED = 4;

export interface BatcherFlowControl {
  /** A call the hub answers after everything sent before it (rejects when the connection fails). */
  confirm: () => Promise<unknown>;
  /** Batches in flight before states wait (default MAX_UNCONFIRMED). */
  window?: number;
}

export class StateBatcher {
  private pending = new Map<string, AgentState>();
  private scheduled = false;
  /** Batches sent that no fence has confirmed yet. */
  private unconfirmed = 0;
  private fenceOut = false;

  constructor(
    private readonly send: (states: AgentState[]) => void,
    /** False while the connection cannot send: states wait (newest per agent) and go out on `resume()`. */
    private readonly canSend: () => boolean,
    private readonly maxBatch = MAX_BATCH,
    private readonly flow?: BatcherFlowControl,
  ) {}

  /** Batches sent and not yet confirmed by the hub (0 without flow control). */
  get inFlight(): number {
    return this.unconfirmed;
  }

  get size(): number {
    return this.pending.size;
  }

  add(states: readonly AgentState[]): void {
    for (const state of states) {
      // Delete first so the agent moves to the end: batches keep the order agents last published in.
      this.pending.delete(state.id);
      this.pending.set(state.id, state);
    }
    this.schedule();
  }

  /**
   * Sends what is pending now (when it can), as far as the window allows; `all` sends everything
   * whatever the window (before another call, which must come after the states published first).
   */
  flush(all = false): void {
    this.scheduled = false;
    if (this.pending.size === 0 || !this.canSend()) return;
    const window = this.flow ? (this.flow.window ?? MAX_UNCONFIRMED) : Infinity;
    if (!all && this.unconfirmed >= window) return; // sent when the fence comes back
    const states = [...this.pending.values()];
    this.pending = new Map();
    let start = 0;
    for (; start < states.length && (all || this.unconfirmed < window); start += this.maxBatch) {
      this.send(states.slice(start, start + this.maxBatch));
      if (this.flow) this.unconfirmed++;
    }
    // What the window held back waits, in order, ahead of anything published later.
    for (let i = start; i < states.length; i++) this.pending.set(states[i].id, states[i]);
    if (this.flow && !this.fenceOut) this.fence();
  }

  private fence(): void {
    this.fenceOut = true;
    const covered = this.unconfirmed;
    this.flow!.confirm().then(
      () => {
        this.fenceOut = false;
        this.unconfirmed = Math.max(0, this.unconfirmed - covered);
        if (this.pending.size > 0) this.flush();
        else if (this.unconfirmed > 0) this.fence();
      },
      () => {
        // The connection failed: nothing is in flight on the next one (see resume()).
        this.fenceOut = false;
        this.unconfirmed = 0;
      },
    );
  }

  /** The connection is back: nothing is in flight on it; send what waited. */
  resume(): void {
    this.unconfirmed = 0;
    this.schedule();
  }

  clear(): void {
    this.pending.clear();
  }

  private schedule(): void {
    if (this.scheduled) return;
    this.scheduled = true;
    queueMicrotask(() => this.flush());
  }
}
