import type { AgentState } from '@cam/protocol';
import type { PublishedMessage } from '../runner/inprocess';

// Time series the report does not keep, gathered from what the run publishes: the smallest distance between two
// members of each convoy at every sample, and each SAR operation's coverage as the service reports it.

export interface Series {
  label: string;
  /** [t (s), value] pairs, t ascending. */
  points: [number, number][];
}

const r3 = (x: number) => Math.round(x * 1000) / 1000;

export class SeriesCollector {
  private readonly members = new Map<string, string[]>();
  private readonly minSeparation = new Map<string, [number, number][]>();
  private readonly coverage = new Map<string, [number, number][]>();
  private sampleT = -1;
  private sample = new Map<string, AgentState>();

  /** A RunOptions.onPublish observer. */
  readonly observe = (m: PublishedMessage, t: number): void => {
    switch (m.topic) {
      case 'ConvoyPlan':
        this.members.set(m.value.id, m.value.members);
        break;
      case 'SarOperation':
        if (m.value.coverage !== undefined) {
          if (!this.coverage.has(m.value.id)) this.coverage.set(m.value.id, []);
          this.coverage.get(m.value.id)!.push([r3(t), m.value.coverage]);
        }
        break;
      case 'AgentState':
        if (t !== this.sampleT) this.flush();
        this.sampleT = t;
        this.sample.set(m.value.id, m.value);
        break;
      default:
        break;
    }
  };

  /** Minimum separation per convoy and coverage per SAR operation. */
  series(): { minSeparation: Series[]; coverage: Series[] } {
    this.flush();
    return {
      minSeparation: [...this.minSeparation].map(([label, points]) => ({ label, points })),
      coverage: [...this.coverage].map(([label, points]) => ({ label, points })),
    };
  }

  private flush(): void {
    if (this.sample.size === 0) return;
    for (const [id, members] of this.members) {
      const states = members.flatMap((m) => (this.sample.has(m) ? [this.sample.get(m)!] : []));
      if (states.length < 2) continue;
      let min = Infinity;
      for (let i = 0; i < states.length; i++) {
        for (let j = i + 1; j < states.length; j++) {
          const [a, b] = [states[i].position, states[j].position];
          min = Math.min(min, Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]));
        }
      }
      if (!this.minSeparation.has(id)) this.minSeparation.set(id, []);
      this.minSeparation.get(id)!.push([r3(this.sampleT), r3(min)]);
    }
    this.sample = new Map();
  }
}
