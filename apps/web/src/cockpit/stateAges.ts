import type { AgentStore } from '../store';

// How old each watched agent's latest state is: a state whose (seq, t) differs from the one seen on
// the previous frame marks an arrival. Compared by value, not by object: compact state frames write
// into the record's one state object in place, JSON states replace it. Only the
// few agents the cockpit watches (the inspected one, those asked for) are checked, once per frame.

const FORGET_MS = 30_000;

export class StateAges {
  private readonly seen = new Map<string, { seq: number; t: number; at: number; asked: number }>();

  watch(id: string, nowMs: number): void {
    const w = this.seen.get(id);
    if (w) w.asked = nowMs;
    else this.seen.set(id, { seq: Number.NaN, t: Number.NaN, at: Number.NaN, asked: nowMs });
  }

  tick(store: AgentStore, nowMs: number): void {
    for (const [id, w] of this.seen) {
      const r = store.get(id);
      if (!r || nowMs - w.asked > FORGET_MS) {
        this.seen.delete(id);
        continue;
      }
      if (r.state.seq !== w.seq || r.state.t !== w.t) {
        w.seq = r.state.seq;
        w.t = r.state.t;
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
