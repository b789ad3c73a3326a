import type { AgentState, Vec3, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';
import type { AgentHost } from '@cam/sim';
import type { FleetBus, VertiportBus } from './bus';
import { TaxiFleet } from './fleet';
import { siteFrame } from './geometry';
import { overlaps } from './schedule';
import { VertiportService } from './service';
import { specSites, type VertiportsSpec } from './spec';

// A scenario's vertiports in the headless runner: the vertiport service, the taxi fleet flying the seeded
// demand, and the measurements of the report. Pad conflicts are measured on the flown states, not taken
// from the schedule: at every report sample, two vehicles inside one pad's volume (padRadius around its
// centre, below padHeight) are a conflict; overlapping slots in the schedule would count too.

export interface DelayFigures { n: number; mean: number; p95: number; max: number }

export interface VertiportFigures {
  id: string;
  name: string;
  pads: number;
  landings: number;
  departures: number;
  /** Occupied pad-seconds over pads x run duration. */
  padUtilisation: number;
  /** Slot start - eta, seconds, over served slots. */
  slotDelay: DelayFigures;
  /** Seconds in the holding pattern per landing. */
  holding: DelayFigures & { held: number };
  longestQueue: number;
  padConflicts: number;
  scheduleOverlaps: number;
  lateRequests: number;
  refused: number;
  cancelled: number;
}

export interface VertiportRunFigures {
  policy: string;
  taxis: number;
  vertiports: VertiportFigures[];
  totals: { landings: number; departures: number; slotDelay: DelayFigures; holding: DelayFigures & { held: number }; padConflicts: number; longestQueue: number };
}

export function delayFigures(values: readonly number[]): DelayFigures {
  if (values.length === 0) return { n: 0, mean: 0, p95: 0, max: 0 };
  const sorted = [...values].sort((a, b) => a - b);
  const round = (x: number) => Math.round(x * 100) / 100;
  return {
    n: sorted.length,
    mean: round(sorted.reduce((s, x) => s + x, 0) / sorted.length),
    p95: round(sorted[Math.min(sorted.length - 1, Math.ceil(0.95 * sorted.length) - 1)]),
    max: round(sorted[sorted.length - 1]),
  };
}

interface PadVolume { vertiport: string; pad: string; at: Vec3 }

export class VertiportRun {
  readonly service: VertiportService;
  readonly fleet: TaxiFleet | null;
  private readonly volumes: PadVolume[];
  private readonly inside = new Map<string, number>();
  private readonly conflicts = new Map<string, number>();
  private readonly taxis: number;

  constructor(bus: VertiportBus & FleetBus, private readonly spec: VertiportsSpec, seed: number, private readonly host: AgentHost) {
    const sites = specSites(spec);
    this.service = new VertiportService(bus, { sites, policy: spec.policy, horizon: spec.horizon, window: spec.window, maxShift: spec.maxShift });
    this.volumes = sites.flatMap((s) => {
      const frame = siteFrame(s, bus.origin);
      return [...frame.pads].map(([pad, at]) => ({ vertiport: s.id, pad, at }));
    });
    for (const s of sites) this.conflicts.set(s.id, 0);
    const fleet = spec.fleet;
    this.taxis = fleet?.taxis ?? 0;
    this.fleet = fleet
      ? new TaxiFleet(bus, {
        sites,
        taxis: Array.from({ length: fleet.taxis }, (_, i) => ({ id: `taxi-${i + 1}`, home: sites[i % sites.length].id })),
        seed,
        turnaround: fleet.turnaround,
        lead: fleet.lead,
        firstWithin: fleet.firstWithin,
        cruiseSpeed: fleet.cruiseSpeed,
        approachSpeed: fleet.approachSpeed,
        dwell: fleet.dwell,
        lateAfter: fleet.lateAfter,
      })
      : null;
    if (this.fleet) for (const [id, position] of this.fleet.startPositions()) host.spawn({ id, type: 'vtol', position, mode: 'landed' });
  }

  onRequest(request: VertiportSlotRequest): void {
    this.service.onRequest(request);
  }

  onSlot(slot: VertiportSlot): void {
    this.fleet?.onSlot(slot);
  }

  /** One report sample: the fleet and the service look at the world, and the pads are checked. */
  sample(): void {
    this.fleet?.tick();
    this.service.tick();
    this.watch(this.host.states());
  }

  private watch(states: readonly AgentState[]): void {
    const r = this.spec.padRadius;
    const h = this.spec.padHeight;
    for (const v of this.volumes) {
      let n = 0;
      for (const s of states) {
        const p = s.position;
        if (Math.abs(p[0] - v.at[0]) > r || Math.abs(p[1] - v.at[1]) > r) continue;
        if (Math.hypot(p[0] - v.at[0], p[1] - v.at[1]) <= r && p[2] - v.at[2] < h) n++;
      }
      const key = `${v.vertiport}/${v.pad}`;
      // A conflict is counted once, when a second vehicle enters (and again for each more).
      const before = this.inside.get(key) ?? 0;
      if (n >= 2 && n > before) this.conflicts.set(v.vertiport, this.conflicts.get(v.vertiport)! + (n - Math.max(1, before)));
      this.inside.set(key, n);
    }
  }

  figures(duration: number): VertiportRunFigures {
    const vertiports: VertiportFigures[] = [];
    const allDelays: number[] = [];
    const allHolds: number[] = [];
    for (const [id, t] of this.service.tallies()) {
      const holds = this.fleet?.tally(id)?.holds ?? [];
      allDelays.push(...t.delays);
      allHolds.push(...holds);
      const scheduleOverlaps = overlaps(t.served).length;
      vertiports.push({
        id,
        name: t.site.name,
        pads: t.site.pads.length,
        landings: t.landings,
        departures: t.departures,
        padUtilisation: Math.round((t.occupiedSeconds / (t.site.pads.length * duration)) * 1000) / 1000,
        slotDelay: delayFigures(t.delays),
        holding: { ...delayFigures(holds), held: holds.filter((x) => x > 0).length },
        longestQueue: t.longestQueue,
        padConflicts: this.conflicts.get(id)! + scheduleOverlaps,
        scheduleOverlaps,
        lateRequests: this.fleet?.tally(id)?.lateRequests ?? 0,
        refused: t.refused,
        cancelled: t.cancelled,
      });
    }
    return {
      policy: this.spec.policy,
      taxis: this.taxis,
      vertiports,
      totals: {
        landings: vertiports.reduce((s, v) => s + v.landings, 0),
        departures: vertiports.reduce((s, v) => s + v.departures, 0),
        slotDelay: delayFigures(allDelays),
        holding: { ...delayFigures(allHolds), held: allHolds.filter((x) => x > 0).length },
        padConflicts: vertiports.reduce((s, v) => s + v.padConflicts, 0),
        longestQueue: Math.max(0, ...vertiports.map((v) => v.longestQueue)),
      },
    };
  }
}
