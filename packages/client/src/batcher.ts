import type { AgentState } from '@cam/protocol';

// Collects the states published during one turn of the event loop and sends them as few
// PublishStates batches: the newest state per agent wins, batches hold at most `maxBatch` states
// (1,000 states are about 200 KB of JSON, well inside the hub's 1 MiB message limit, and short
// enough not to hold up other messages of the connection).

export const MAX_BATCH = 1_000;

export class StateBatcher {
  private pending = new Map<string, AgentState>();
  private scheduled = false;

  constructor(
    private readonly send: (states: AgentState[]) => void,
    /** False while the connection cannot send: states wait (newest per agent) and go out on `resume()`. */
    private readonly canSend: () => boolean,
    private readonly maxBatch = MAX_BATCH,
  ) {}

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

  /** Sends what is pending now (when it can). */
  flush(): void {
    this.scheduled = false;
    if (this.pending.size === 0 || !this.canSend()) return;
    const states = [...this.pending.values()];
    this.pending = new Map();
    for (let start = 0; start < states.length; start += this.maxBatch) {
      this.send(states.slice(start, start + this.maxBatch));
    }
  }

  /** The connection is back: send what waited. */
  resume(): void {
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
