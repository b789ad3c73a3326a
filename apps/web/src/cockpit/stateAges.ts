import type { AgentState } from '@cam/protocol';
import type { AgentStore } from '../store';

// How old each watched agent's latest state is: the store replaces a record's state object on
// every state received (or simulated), so a new object seen on a frame marks an arrival. Only the
// few agents the cockpit watches (the inspected one, those asked for) are checked, once per frame.

const FORGET_MS = 30_000;

export class StateAges {
  private readonly seen = new Map<string, { state: AgentState; at: number; asked: number }>();

  watch(id: string, nowMs: number): void {
    const w = this.seen.get(id);
    if (w) w.asked = nowMs;
    else this.seen.set(id, { state: undefined as unknown as AgentState, at: Number.NaN, asked: nowMs });
  }

  tick(store: AgentStore, nowMs: number): void {
    for (const [id, w] of this.seen) {
      const r = store.get(id);
      if (!r || nowMs - w.asked > FORGET_MS) {
        this.seen.delete(id);
        continue;
      }
      if (r.state !== w.state) {
        w.state = r.state;
        w.at = nowMs;
      }
    }
  }

  /** Seconds since the latest state arrived; undefined before the agent was watched for a frame. */
  age(id: string, nowMs: number): number | undefined {
    const w = this.seen.get(id);
    if (!w || Number.isNaN(w.at)) return undefined;
    return Math.max(0, (nowMs - w.at) / 1000);
  }
}
