import type { AgentState, ConvoyPlan } from '@cam/protocol';
import type { AgentHost } from '@cam/sim';
import type { ServiceBus } from './bus';
import type { ReplanRecord } from './convoy';
import { type CellRecord, type HazardCell, WeatherService, type WeatherServiceOptions, cellCenter } from './weather';

// The weather service inside the headless runner, and the report's weather figures. Intrusions are
// measured against the moving cells themselves (not the zones the service closed): an agent inside a
// cell's disc, between its floor and ceiling, while the cell lives.

const r = (x: number, d = 2): number => Math.round(x * 10 ** d) / 10 ** d;

export interface WeatherFigures {
  cells: (CellRecord & { radius: number })[];
  /** Times an agent entered a live cell, and agent-seconds spent inside. */
  intrusions: number;
  intrusionSeconds: number;
  /** Smallest distance from any agent to a live cell's edge, metres (negative: inside). */
  minClearance: number | null;
  /** Convoy replans that avoid a hazard zone. */
  reroutes: { convoyId: string; t: number; revision: number; avoiding: string[] }[];
}

export class WeatherRun {
  readonly service: WeatherService;
  private readonly inside = new Set<string>();
  private intrusions = 0;
  private intrusionSeconds = 0;
  private minClearance = Infinity;

  constructor(bus: ServiceBus, cells: readonly HazardCell[], options: WeatherServiceOptions, private readonly host: AgentHost) {
    this.service = new WeatherService(bus, cells, options);
  }

  onConvoyPlan(plan: ConvoyPlan): void {
    this.service.onConvoyPlan(plan);
  }

  /** Every report sample: the service (publishes and lifts zones), then the figures. */
  sample(dt: number): void {
    this.service.tick();
    const t = this.host.time;
    const cells = this.service.activeAt(t);
    const now = new Set<string>();
    for (const s of this.host.states() as AgentState[]) {
      if (s.mode === 'landed') continue;
      for (const cell of cells) {
        if (s.position[2] < cell.floor || s.position[2] > cell.ceiling) continue;
        const c = cellCenter(cell, t);
        const clearance = Math.hypot(s.position[0] - c[0], s.position[1] - c[1]) - cell.radius;
        if (clearance < this.minClearance) this.minClearance = clearance;
        if (clearance < 0) {
          const key = `${s.id}|${cell.id}`;
          now.add(key);
          if (!this.inside.has(key)) this.intrusions++;
          this.intrusionSeconds += dt;
        }
      }
    }
    this.inside.clear();
    for (const k of now) this.inside.add(k);
  }

  figures(replans: readonly ReplanRecord[]): WeatherFigures {
    return {
      cells: this.service.records.map((c) => ({
        ...c,
        publishedAt: r(c.publishedAt),
        liftedAt: c.liftedAt === null ? null : r(c.liftedAt),
        encounterAt: c.encounterAt === null ? null : r(c.encounterAt),
        radius: this.service.cells.find((x) => x.id === c.id)!.radius,
      })),
      intrusions: this.intrusions,
      intrusionSeconds: r(this.intrusionSeconds),
      minClearance: Number.isFinite(this.minClearance) ? r(this.minClearance, 1) : null,
      reroutes: replans
        .filter((p) => p.avoiding.some((z) => z.startsWith('hazard-')))
        .map((p) => ({ convoyId: p.convoyId, t: r(p.t), revision: p.revision, avoiding: p.avoiding })),
    };
  }
}
