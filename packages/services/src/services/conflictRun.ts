import type { AgentCommand, AgentState, Command, ConflictAdvisory, ConvoyPlan, Vec3 } from '@cam/protocol';
import { ConflictDetector } from '@cam/sim';
import type { AgentHost } from '@cam/sim';
import type { ServiceBus } from './bus';
import { ConflictService, type ConflictServiceOptions, type ConflictServiceStats } from './conflicts';

// The conflict service inside the headless runner, and the report's conflict figures. The figures are
// measured independently of the service (its own detector over every sampled state), so a run with
// resolution off and one with it on are measured the same way.

const r = (x: number, d = 2): number => Math.round(x * 10 ** d) / 10 ** d;

interface Flown {
  last: Vec3;
  flown: number;
  /** Distance flown before the current route was given, m. */
  before: number;
  /** The current route from where it was given: its start and waypoints (null for a loop). */
  route: Vec3[] | null;
  tolerance: number;
}

/** Arc length along a polyline to the point nearest p. */
function progress(route: readonly Vec3[], p: Vec3): number {
  let best = Infinity;
  let at = 0;
  let along = 0;
  for (let i = 1; i < route.length; i++) {
    const a = route[i - 1];
    const b = route[i];
    const e = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    const len = Math.hypot(e[0], e[1], e[2]);
    const t = len > 0 ? Math.min(1, Math.max(0, ((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1] + (p[2] - a[2]) * e[2]) / (len * len))) : 0;
    const d = Math.hypot(a[0] + t * e[0] - p[0], a[1] + t * e[1] - p[1], a[2] + t * e[2] - p[2]);
    if (d < best) {
      best = d;
      at = along + t * len;
    }
    along += len;
  }
  return at;
}

export interface ConflictFigures {
  rpz: number;
  hpz: number;
  lookahead: number;
  resolve: ConflictServiceOptions['resolve'];
  /** Distinct pairs ever predicted in conflict (sampled at the report rate). */
  conflictPairs: number;
  /** Distinct pairs that ever lost separation (horizontal < rpz and vertical < hpz). */
  lossPairs: number;
  /** Times a pair entered a loss of separation. */
  lossEvents: number;
  /** Sum over pairs of the time spent in a loss, seconds. */
  lossSeconds: number;
  /** Smallest horizontal distance of any pair within hpz vertically, metres (null: none came within rpz). */
  closestLoss: number | null;
  distance: {
    /** Agents flying a (non-loop) waypoint route, and how many reached its last waypoint. */
    routed: number;
    arrived: number;
    /** Metres flown by those agents. */
    flown: number;
    /** Metres of route they made good: the arc length to the route point nearest where each is. */
    progress: number;
    /** Flown minus made good, metres: the detours. */
    extra: number;
  };
  service: ConflictServiceStats;
}

export class ConflictRun {
  readonly service: ConflictService;
  readonly advisories: ConflictAdvisory[] = [];
  private readonly detector: ConflictDetector;
  private readonly inLoss = new Set<string>();
  private readonly lossPairs = new Set<string>();
  private readonly conflictPairs = new Set<string>();
  private readonly flown = new Map<string, Flown>();
  private lossEvents = 0;
  private lossSeconds = 0;
  private closestLoss = Infinity;

  constructor(private readonly bus: ServiceBus, readonly options: Readonly<ConflictServiceOptions>, private readonly host: AgentHost) {
    this.service = new ConflictService(bus, options, (a) => this.advisories.push(a));
    this.detector = new ConflictDetector({ rpz: options.rpz, hpz: options.hpz, lookahead: options.lookahead });
  }

  /** An agent given a command at the start (scenario) or later by anyone. */
  commanded(agentId: string, command: Command, issuedBy: string, position?: Vec3): void {
    this.service.track(agentId, command, issuedBy);
    if (issuedBy === this.bus.ownerId || command.kind !== 'waypoints') return;
    const from = position ?? this.host.state(agentId)?.position;
    if (!from) return;
    const known = this.flown.get(agentId);
    const flown = known?.flown ?? 0;
    this.flown.set(agentId, {
      last: known?.last ?? [...from],
      flown,
      before: flown,
      route: command.loop ? null : [[...from], ...command.waypoints],
      tolerance: command.tolerance ?? 1.5,
    });
  }

  /** Hooks for the runner's publication queue. */
  onCommand(c: AgentCommand): void {
    this.commanded(c.agentId, c.command, c.issuedBy);
  }
  onConvoyPlan(plan: ConvoyPlan): void {
    this.service.onConvoyPlan(plan);
  }

  /** Every report sample: the service's cycle (when due) and the figures. */
  sample(dt: number): void {
    const states = this.host.states();
    this.service.tick(states.map((state) => ({ id: state.id, type: this.host.typeOf(state.id)!, state })));
    this.measure(states, dt);
  }

  private measure(states: readonly AgentState[], dt: number): void {
    for (const s of states) {
      const f = this.flown.get(s.id);
      if (!f) continue;
      f.flown += Math.hypot(s.position[0] - f.last[0], s.position[1] - f.last[1], s.position[2] - f.last[2]);
      f.last = [...s.position];
    }
    const flying = states.filter((s) => s.mode !== 'landed').sort((p, q) => (p.id < q.id ? -1 : p.id > q.id ? 1 : 0));
    const n = flying.length;
    const pos = new Float64Array(3 * n);
    const vel = new Float64Array(3 * n);
    flying.forEach((s, i) => {
      for (let c = 0; c < 3; c++) {
        pos[3 * i + c] = s.position[c];
        vel[3 * i + c] = s.velocity[c];
      }
    });
    const found = this.detector.detect(pos, vel, n);
    for (const c of found.conflicts) this.conflictPairs.add(`${flying[c.a].id}|${flying[c.b].id}`);
    const now = new Set<string>();
    for (const l of found.losses) {
      const key = `${flying[l.a].id}|${flying[l.b].id}`;
      now.add(key);
      if (!this.inLoss.has(key)) this.lossEvents++;
      this.lossPairs.add(key);
      this.lossSeconds += dt;
      if (l.distance < this.closestLoss) this.closestLoss = l.distance;
    }
    this.inLoss.clear();
    for (const k of now) this.inLoss.add(k);
  }

  figures(): ConflictFigures {
    let routed = 0;
    let arrived = 0;
    let flown = 0;
    let made = 0;
    for (const f of this.flown.values()) {
      if (!f.route) continue;
      routed++;
      const end = f.route[f.route.length - 1];
      if (Math.hypot(f.last[0] - end[0], f.last[1] - end[1], f.last[2] - end[2]) <= Math.max(2 * f.tolerance, 5)) arrived++;
      flown += f.flown - f.before;
      made += progress(f.route, f.last);
    }
    return {
      rpz: this.options.rpz,
      hpz: this.options.hpz,
      lookahead: this.options.lookahead,
      resolve: this.options.resolve,
      conflictPairs: this.conflictPairs.size,
      lossPairs: this.lossPairs.size,
      lossEvents: this.lossEvents,
      lossSeconds: r(this.lossSeconds),
      closestLoss: Number.isFinite(this.closestLoss) ? r(this.closestLoss) : null,
      distance: { routed, arrived, flown: r(flown, 1), progress: r(made, 1), extra: r(flown - made, 1) },
      service: { ...this.service.stats },
    };
  }
}
