// The previous state path of the memory store, kept for the benchmarks only: the baseline that
// bench/store-states.ts times next to today's Quotas.admitStates + MemoryWorldStore.applyStates +
// snapshotBuilder in the same run. It is a copy of that code as it was before the per-agent entries:
// a token bucket per agent id in a Map per connection, a copy of the whole record per stored state
// (records were replaced, never changed), an `accepted` array built per batch, and a snapshot cache
// keyed on record identity. Nothing ships it.
import type { AgentState } from '@cam/protocol';
import { PreEncoded } from '../../apps/hub/src/signalr/pre-encoded';
import { snapshotOf } from '../../apps/hub/src/cam/agent-snapshot';
import { stateViolation } from '../../apps/hub/src/cam/rules';
import type { AgentRecord, ApplyStatesResult, OwnerRef, StateRefusal } from '../../apps/hub/src/cam/store';

class PreviousTokenBucket {
  private tokens: number;
  private at: number;

  constructor(
    private readonly rate: number,
    now: number,
    private readonly burst = rate,
  ) {
    this.tokens = burst;
    this.at = now;
  }

  take(now: number): boolean {
    if (now > this.at) {
      this.tokens = Math.min(this.burst, this.tokens + ((now - this.at) * this.rate) / 1000);
      this.at = now;
    }
    if (this.tokens < 1) return false;
    this.tokens--;
    return true;
  }
}

/** Quotas.admitStates as it was (the connection's use record reduced to its bucket map). */
export class PreviousStateQuotas {
  private readonly byConnection = new Map<string, { states?: Map<string, PreviousTokenBucket> }>();

  constructor(
    private readonly statesPerAgentPerSecond: number,
    private readonly agentsPerServiceOwner: number,
    private readonly now: () => number,
  ) {}

  admitStates(connectionId: string, states: readonly AgentState[]): { admitted: readonly AgentState[]; over: string[] } {
    let use = this.byConnection.get(connectionId);
    if (!use) this.byConnection.set(connectionId, (use = {}));
    const buckets = (use.states ??= new Map());
    if (buckets.size > this.agentsPerServiceOwner) buckets.clear();
    const now = this.now();
    let over: string[] | undefined;
    let admitted: AgentState[] | undefined;
    for (let i = 0; i < states.length; i++) {
      const id = states[i].id;
      let bucket = buckets.get(id);
      if (!bucket) buckets.set(id, (bucket = new PreviousTokenBucket(this.statesPerAgentPerSecond, now, 2 * this.statesPerAgentPerSecond)));
      if (bucket.take(now)) {
        admitted?.push(states[i]);
      } else {
        if (!admitted) admitted = states.slice(0, i);
        (over ??= []).push(id);
      }
    }
    return { admitted: admitted ?? states, over: over ?? [] };
  }
}

/** MemoryWorldStore's agent map, applyStates and contents as they were. */
export class PreviousAgentStore {
  readonly agents = new Map<string, AgentRecord>();

  constructor(private readonly now: () => number) {}

  put(record: AgentRecord): void {
    this.agents.set(record.announcement.id, record);
  }

  async applyStates(states: readonly AgentState[], owner: OwnerRef): Promise<ApplyStatesResult> {
    const accepted: AgentState[] = [];
    let refused: StateRefusal[] | undefined;
    const stateAt = this.now();
    for (let index = 0; index < states.length; index++) {
      const state = states[index];
      const record = this.agents.get(state.id);
      const violation = stateViolation(record, state, owner);
      if (violation) {
        (refused ??= []).push({ index, reason: violation.reason, message: violation.detail });
        continue;
      }
      this.agents.set(state.id, { ...record!, state, stateAt });
      accepted.push(state);
    }
    return { accepted, refused: refused ?? [] };
  }

  contents(): AgentRecord[] {
    return [...this.agents.values()];
  }
}

/** snapshotBuilder as it was (no handles, no zones): each agent's entry cached on its record's identity. */
export function previousSnapshotBuilder(store: PreviousAgentStore, now: () => number): () => PreEncoded {
  const entries = new WeakMap<AgentRecord, PreEncoded>();
  const entryOf = (record: AgentRecord): PreEncoded => {
    let entry = entries.get(record);
    if (!entry) entries.set(record, (entry = new PreEncoded({ ...snapshotOf(record), epoch: record.epoch })));
    return entry;
  };
  return () => new PreEncoded({ hubTime: now(), agents: store.contents().map(entryOf) });
}
