import type { AgentState, ConvoyPlan, SarOperation } from '@cam/protocol';
import { convoyFigures } from './convoyMetrics';
import { RingSeries } from './ring';

// Every series the metrics panel plots, keyed `<group>:<name>` (e.g. `cohesion:convoy-1`,
// `coverage:sar-1`, `hub:out`), each a ring buffer of [seconds, value].

export type SeriesGroup = 'cohesion' | 'polarisation' | 'minSeparation' | 'coverage' | 'hub';
export const GROUPS: readonly SeriesGroup[] = ['cohesion', 'polarisation', 'minSeparation', 'coverage', 'hub'];

export const DEFAULT_CAPACITY = 8192;

export class MetricsSeries {
  readonly series = new Map<string, RingSeries>();
  /** Bumped on every push: lets the panel redraw only when something changed. */
  version = 0;

  constructor(readonly capacity = DEFAULT_CAPACITY) {}

  push(group: SeriesGroup, name: string, t: number, value: number): void {
    const key = `${group}:${name}`;
    let s = this.series.get(key);
    if (!s) this.series.set(key, (s = new RingSeries(this.capacity)));
    s.push(t, value);
    this.version++;
  }

  /** One sample of the convoy and SAR figures from the states and world the tab has at time t (s). */
  sample(t: number, states: ReadonlyMap<string, AgentState>, convoys: Iterable<ConvoyPlan>, operations: Iterable<SarOperation>): void {
    for (const plan of convoys) {
      if (plan.status === 'arrived') continue; // the report stops sampling a convoy once it arrived
      const f = convoyFigures(plan, states);
      if (!f) continue;
      this.push('cohesion', plan.id, t, f.cohesion);
      this.push('polarisation', plan.id, t, f.polarisation);
      if (Number.isFinite(f.minSeparation)) this.push('minSeparation', plan.id, t, f.minSeparation);
    }
    for (const op of operations) if (op.coverage !== undefined && op.status !== 'announced') this.push('coverage', op.name || op.id, t, op.coverage);
  }

  clear(): void {
    this.series.clear();
    this.version++;
  }

  /** Names in a group, sorted. */
  names(group: SeriesGroup): string[] {
    const prefix = `${group}:`;
    return [...this.series.keys()].filter((k) => k.startsWith(prefix)).map((k) => k.slice(prefix.length)).sort();
  }

  get(group: SeriesGroup, name: string): RingSeries | undefined {
    return this.series.get(`${group}:${name}`);
  }
}

/**
 * Aligns several series onto one x axis for uPlot (the union of their times, null where a series has
 * no point), keeping points with x <= `until`.
 */
export function aligned(list: RingSeries[], until = Infinity): (number | null)[][] {
  const columns = list.map((s) => s.arrays(until));
  const xs = [...new Set(columns.flatMap(([x]) => x))].sort((a, b) => a - b);
  const index = new Map(xs.map((x, i) => [x, i]));
  const out: (number | null)[][] = [xs];
  for (const [x, y] of columns) {
    const col: (number | null)[] = new Array<number | null>(xs.length).fill(null);
    for (let i = 0; i < x.length; i++) col[index.get(x[i])!] = y[i];
    out.push(col);
  }
  return out;
}
