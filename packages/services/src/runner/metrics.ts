import type { AgentState, ConvoyPlan } from '@cam/protocol';
import { convoyInstant, SpatialHash } from '@cam/sim';
import { signedDistance, type Obstacle } from '../geometry/obstacles';

// The figures a scenario report gives, gathered from samples of every agent's state: convoy cohesion and
// alignment, separation between agents, and zone intrusions by agents not exempt from the zone.

export interface Summary {
  min: number;
  max: number;
  mean: number;
  p50: number;
  p95: number;
  final: number;
  /** [t, value] pairs: the worst value (max, or min for `low`) in each of equal time buckets. */
  series: [number, number][];
}

export interface Closest {
  value: number;
  between: [string, string] | null;
  t: number;
}

export interface ActiveZone {
  obstacle: Obstacle;
  exempt: ReadonlySet<string>;
}

interface ZoneTally {
  id: string;
  from: number;
  to: number | null;
  exempt: string[];
  entries: number;
  seconds: number;
  agents: Set<string>;
  /** Closest horizontal approach of a non-exempt agent to the zone's edge while active (negative inside). */
  clearance: number;
  closestAgent: string | null;
}

const r = (x: number, d = 3): number => (Number.isFinite(x) ? Math.round(x * 10 ** d) / 10 ** d : x);

/** Summarises a series; `worst` picks the bucket's representative (max for spread, min for alignment). */
function summarise(ts: number[], vs: number[], points: number, worst: 'max' | 'min'): Summary {
  if (vs.length === 0) return { min: 0, max: 0, mean: 0, p50: 0, p95: 0, final: 0, series: [] };
  const sorted = [...vs].sort((a, b) => a - b);
  const q = (p: number) => sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))];
  const buckets = Math.min(points, vs.length);
  const series: [number, number][] = [];
  for (let b = 0; b < buckets; b++) {
    const i0 = Math.floor((b * vs.length) / buckets);
    const i1 = Math.floor(((b + 1) * vs.length) / buckets);
    let v = vs[i0];
    for (let i = i0; i < i1; i++) v = worst === 'max' ? Math.max(v, vs[i]) : Math.min(v, vs[i]);
    series.push([r(ts[i1 - 1], 2), r(v)]);
  }
  return {
    min: r(sorted[0]),
    max: r(sorted[sorted.length - 1]),
    mean: r(vs.reduce((s, v) => s + v, 0) / vs.length),
    p50: r(q(0.5)),
    p95: r(q(0.95)),
    final: r(vs[vs.length - 1]),
    series,
  };
}

class ConvoyTally {
  readonly t: number[] = [];
  readonly diameter: number[] = [];
  readonly polarisation: number[] = [];
  closest: Closest = { value: Infinity, between: null, t: 0 };
  flown = 0;
  private last: number[] | null = null;
  arrivedAt: number | null = null;

  constructor(readonly id: string) {}

  sample(t: number, plan: ConvoyPlan, byId: Map<string, AgentState>): void {
    const members = plan.members.map((id) => byId.get(id)).filter((s): s is AgentState => s !== undefined);
    if (members.length === 0) return;
    const now = convoyInstant(members);
    if (now.between && now.closest < this.closest.value) this.closest = { value: now.closest, between: now.between, t };
    const leader = byId.get(plan.leaderId);
    if (leader) {
      if (this.last) this.flown += Math.hypot(leader.position[0] - this.last[0], leader.position[1] - this.last[1]);
      this.last = [leader.position[0], leader.position[1]];
    }
    this.t.push(t);
    this.diameter.push(now.diameter);
    this.polarisation.push(now.polarisation);
  }
}

export class Metrics {
  private readonly convoys = new Map<string, ConvoyTally>();
  private readonly zones = new Map<string, ZoneTally>();
  private readonly inside = new Set<string>();
  private closest: Closest = { value: Infinity, between: null, t: 0 };
  private losses = 0;
  private readonly lossPairs = new Set<string>();
  private samples = 0;
  private readonly hash: SpatialHash;
  private pos = new Float64Array(0);
  private candidates = new Int32Array(0);

  constructor(private readonly separation: number, private readonly dtSample: number, private readonly seriesPoints: number) {
    this.hash = new SpatialHash(Math.max(separation, 100));
  }

  zoneChanged(id: string, t: number, active: boolean, exempt: readonly string[]): void {
    const tally = this.zones.get(id);
    if (active && (!tally || tally.to !== null)) {
      this.zones.set(id, { id, from: t, to: null, exempt: [...exempt].sort(), entries: tally?.entries ?? 0, seconds: tally?.seconds ?? 0, agents: tally?.agents ?? new Set(), clearance: tally?.clearance ?? Infinity, closestAgent: tally?.closestAgent ?? null });
    } else if (!active && tally && tally.to === null) tally.to = t;
    else if (active && tally) tally.exempt = [...exempt].sort();
  }

  arrived(convoyId: string, t: number): void {
    const c = this.convoys.get(convoyId);
    if (c && c.arrivedAt === null) c.arrivedAt = t;
  }

  sample(t: number, states: readonly AgentState[], plans: readonly ConvoyPlan[], zones: readonly ActiveZone[]): void {
    this.samples++;
    const byId = new Map(states.map((s) => [s.id, s]));
    for (const plan of plans) {
      let tally = this.convoys.get(plan.id);
      if (!tally) this.convoys.set(plan.id, (tally = new ConvoyTally(plan.id)));
      if (tally.arrivedAt === null) tally.sample(t, plan, byId);
    }
    this.separationSample(t, states);
    for (const zone of zones) this.intrusionSample(zone, states);
  }

  private separationSample(t: number, states: readonly AgentState[]): void {
    // Spatial hash with cells at least the threshold wide (and 100 m): pairs closer than that are always found.
    const n = states.length;
    if (this.pos.length < 3 * n) {
      this.pos = new Float64Array(3 * n);
      this.candidates = new Int32Array(n);
    }
    const pos = this.pos;
    for (let i = 0; i < n; i++) {
      const p = states[i].position;
      pos[3 * i] = p[0];
      pos[3 * i + 1] = p[1];
      pos[3 * i + 2] = p[2];
    }
    this.hash.build(pos, n);
    const out = this.candidates;
    for (let i = 0; i < n; i++) {
      const count = this.hash.query(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], out);
      for (let c = 0; c < count; c++) {
        const j = out[c];
        if (j <= i) continue;
        const dx = pos[3 * i] - pos[3 * j];
        const dy = pos[3 * i + 1] - pos[3 * j + 1];
        const dz = pos[3 * i + 2] - pos[3 * j + 2];
        const d = Math.sqrt(dx * dx + dy * dy + dz * dz);
        if (d < this.closest.value) this.closest = { value: d, between: [states[i].id, states[j].id].sort() as [string, string], t };
        if (d < this.separation) {
          this.losses++;
          this.lossPairs.add([states[i].id, states[j].id].sort().join(' '));
        }
      }
    }
  }

  private intrusionSample(zone: ActiveZone, states: readonly AgentState[]): void {
    const tally = this.zones.get(zone.obstacle.id);
    if (!tally) return;
    const { obstacle } = zone;
    for (const s of states) {
      if (zone.exempt.has(s.id)) continue;
      const [x, y, z] = s.position;
      const key = `${obstacle.id} ${s.id}`;
      const withinBand = z >= obstacle.floor && z <= obstacle.ceiling;
      const d = withinBand ? signedDistance([x, y], obstacle.shape) : Infinity;
      if (d < tally.clearance) {
        tally.clearance = d;
        tally.closestAgent = s.id;
      }
      if (d < 0) {
        if (!this.inside.has(key)) {
          this.inside.add(key);
          tally.entries++;
          tally.agents.add(s.id);
        }
        tally.seconds += this.dtSample;
      } else this.inside.delete(key);
    }
  }

  convoyFigures(id: string) {
    const c = this.convoys.get(id);
    if (!c) return null;
    return {
      cohesion: summarise(c.t, c.diameter, this.seriesPoints, 'max'),
      polarisation: summarise(c.t, c.polarisation, this.seriesPoints, 'min'),
      minSeparation: { value: r(c.closest.value), between: c.closest.between, t: r(c.closest.t, 2) },
      leaderFlown: r(c.flown, 1),
      arrivedAt: c.arrivedAt === null ? null : r(c.arrivedAt, 2),
    };
  }

  separationFigures() {
    return {
      threshold: this.separation,
      min: { value: r(this.closest.value), between: this.closest.between, t: r(this.closest.t, 2) },
      lossSamples: this.losses,
      lossPairs: [...this.lossPairs].sort(),
      samples: this.samples,
    };
  }

  zoneFigures() {
    const zones = [...this.zones.values()].map((z) => ({
      id: z.id,
      activeFrom: r(z.from, 2),
      activeTo: z.to === null ? null : r(z.to, 2),
      exempt: z.exempt,
      intrusions: z.entries,
      intrusionSeconds: r(z.seconds, 2),
      intruders: [...z.agents].sort(),
      minClearance: Number.isFinite(z.clearance) ? r(z.clearance, 2) : null,
      closestAgent: z.closestAgent,
    }));
    return {
      zones,
      intrusions: zones.reduce((s, z) => s + z.intrusions, 0),
      intrusionSeconds: r(zones.reduce((s, z) => s + z.intrusionSeconds, 0), 2),
    };
  }
}
