import type { AgentRecord } from '../store';

// The agent list's order. With 10,000 agents, sorting the whole list four times a second with
// localeCompare(…, { numeric: true }) (a collator made per comparison) held the main thread for
// about half of each second; here one collator compares keys computed once per record, and an
// order by a text the store changes only with its membership (name, type, owner) is kept until the
// membership, the filter or the sort changes.

export type SortKey = 'name' | 'type' | 'owner' | 'mode' | 'speed';

const collator = new Intl.Collator(undefined, { numeric: true });

export function speedOf(r: AgentRecord): number {
  const v = r.state.velocity;
  return Math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

export class AgentOrder {
  private stamp = '';
  private sorted: AgentRecord[] = [];

  constructor(private readonly text: (r: AgentRecord, key: Exclude<SortKey, 'speed'>) => string) {}

  /**
   * `records` (already filtered) in the order of `key` and `dir` (1 or -1). `stamp` names what the
   * list was made from (membership, filter): an order by name, type or owner with the same stamp is
   * reused as it is ('' never is); mode and speed change on their own and are sorted every time.
   */
  order(records: readonly AgentRecord[], key: SortKey, dir: number, stamp: string): AgentRecord[] {
    const full = `${key}${dir}|${stamp}`;
    const steady = stamp !== '' && (key === 'name' || key === 'type' || key === 'owner');
    if (steady && full === this.stamp && this.sorted.length === records.length) return this.sorted;
    const n = records.length;
    const idx = Array.from({ length: n }, (_, i) => i);
    if (key === 'speed') {
      const v = records.map(speedOf);
      idx.sort((a, b) => dir * (v[a] - v[b]));
    } else {
      const t = records.map((r) => this.text(r, key));
      idx.sort((a, b) => dir * collator.compare(t[a], t[b]));
    }
    this.sorted = idx.map((i) => records[i]);
    this.stamp = steady ? full : '';
    return this.sorted;
  }
}
