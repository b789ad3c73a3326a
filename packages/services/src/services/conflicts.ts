import type { AgentState, Command, ConflictAdvisory, ConflictPairInfo, ConflictResolution, ConvoyPlan, Vec3, VehicleType } from '@cam/protocol';
import { ConflictDetector, type MvpParams, type ResolutionMode, addMvpDelta, clampVelocity, maxClimb, maxDescent, resumeIndex, vehicleParams } from '@cam/sim';
import type { ServiceBus } from './bus';

// The conflict service: every cycle, state-based detection over all flying agents, and (when on) MVP
// resolution for the agents that opted in, sent as ordinary velocity commands through the bus; an
// agent whose conflicts are behind it (horizontally past closest approach, no loss) is sent back to
// its route (direct to the next waypoint, as BlueSky's resume). Each cycle's view is published as a
// ConflictAdvisory.
//
// Convoys stay intact by not manoeuvring: a convoy member is never commanded by this service (the
// N-convoy model keeps its members apart), pairs inside one convoy are not conflicts here, and an
// opted-in agent that meets a convoy resolves alone against each member it conflicts with, so the
// whole push is its own (a non-cooperative intruder, as BlueSky resolves against non-resolving traffic).

export interface ConflictServiceOptions {
  rpz: number;
  hpz: number;
  lookahead: number;
  /** 'off': detect and advise only. */
  resolve: 'off' | ResolutionMode;
  /** Vehicle types that resolve (opt in by type). */
  types: readonly VehicleType[];
  /** Agents that resolve whatever their type (opt in by id). */
  agents?: readonly string[];
  resofach: number;
  resofacv: number;
  /** Detection cycle, seconds. */
  period: number;
}

/** What the service sees of one agent each cycle. */
export interface TrafficAgentView {
  id: string;
  type: VehicleType;
  state: AgentState;
}

interface Resolving {
  against: Set<string>;
}

export interface ConflictServiceStats {
  cycles: number;
  advisories: number;
  resolutionCommands: number;
  resumeCommands: number;
  /** Agents that were commanded at least once. */
  resolvedAgents: number;
}

export class ConflictService {
  readonly stats: ConflictServiceStats = { cycles: 0, advisories: 0, resolutionCommands: 0, resumeCommands: 0, resolvedAgents: 0 };
  private readonly detector: ConflictDetector;
  private readonly mvp: MvpParams;
  private readonly routes = new Map<string, Command>();
  private readonly resolving = new Map<string, Resolving>();
  private readonly convoyOf = new Map<string, string>();
  private readonly everResolved = new Set<string>();
  private readonly optedIn: ReadonlySet<string>;
  private nextCycle = -Infinity;
  private lastHadConflicts = false;

  constructor(
    private readonly bus: ServiceBus,
    readonly options: Readonly<ConflictServiceOptions>,
    private readonly publish: (advisory: ConflictAdvisory) => void,
  ) {
    this.detector = new ConflictDetector({ rpz: options.rpz, hpz: options.hpz, lookahead: options.lookahead });
    if (!(options.period > 0)) throw new Error(`conflict service: period must be > 0, got ${options.period}`);
    this.mvp = { rpz: options.rpz, hpz: options.hpz, resofach: options.resofach, resofacv: options.resofacv, mode: options.resolve === 'off' ? 'horizontal' : options.resolve, minTime: 1 };
    this.optedIn = new Set(options.agents ?? []);
  }

  /** A command someone sent an agent: its route to return to. An outside command ends a resolution. */
  track(agentId: string, command: Command, issuedBy: string): void {
    if (issuedBy === this.bus.ownerId) return;
    this.routes.set(agentId, command);
    this.resolving.delete(agentId);
  }

  onConvoyPlan(plan: ConvoyPlan): void {
    for (const [id, convoy] of this.convoyOf) if (convoy === plan.id) this.convoyOf.delete(id);
    if (plan.status === 'arrived') return;
    for (const m of plan.members) {
      this.convoyOf.set(m, plan.id);
      this.resolving.delete(m);
    }
  }

  forget(agentId: string): void {
    this.routes.delete(agentId);
    this.resolving.delete(agentId);
    this.convoyOf.delete(agentId);
  }

  private resolves(a: TrafficAgentView): boolean {
    if (this.options.resolve === 'off' || this.convoyOf.has(a.id)) return false;
    return this.optedIn.has(a.id) || this.options.types.includes(a.type);
  }

  /** Runs a cycle when one is due (bus clock). Returns the advisory it published, if any. */
  tick(traffic: readonly TrafficAgentView[]): ConflictAdvisory | null {
    const now = this.bus.now();
    if (now < this.nextCycle - 1e-9) return null;
    this.nextCycle = now + this.options.period;
    return this.cycle(traffic, now);
  }

  private cycle(traffic: readonly TrafficAgentView[], now: number): ConflictAdvisory | null {
    this.stats.cycles++;
    const flying = traffic.filter((a) => a.state.mode !== 'landed').sort((p, q) => (p.id < q.id ? -1 : p.id > q.id ? 1 : 0));
    const n = flying.length;
    const pos = new Float64Array(3 * n);
    const vel = new Float64Array(3 * n);
    flying.forEach((a, i) => {
      for (let c = 0; c < 3; c++) {
        pos[3 * i + c] = a.state.position[c];
        vel[3 * i + c] = a.state.velocity[c];
      }
    });
    const found = this.detector.detect(pos, vel, n);
    const lossKeys = new Set(found.losses.map((l) => `${l.a}|${l.b}`));
    const conflicts: ConflictPairInfo[] = [];
    const delta = new Map<number, Float64Array>();
    const against = new Map<number, string[]>();
    const inConflict = new Set<number>();
    for (const c of found.conflicts) {
      const A = flying[c.a];
      const B = flying[c.b];
      const ca = this.convoyOf.get(A.id);
      if (ca !== undefined && ca === this.convoyOf.get(B.id)) continue;
      conflicts.push({
        a: A.id, b: B.id, tcpa: c.tcpa, dcpa: c.dcpa,
        tin: Number.isFinite(c.tin) ? c.tin : null, tout: Number.isFinite(c.tout) ? c.tout : null,
        loss: lossKeys.has(`${c.a}|${c.b}`),
      });
      inConflict.add(c.a);
      inConflict.add(c.b);
      for (const [own, other, sign] of [[c.a, c.b, 1], [c.b, c.a, -1]] as const) {
        if (!this.resolves(flying[own])) continue;
        let d = delta.get(own);
        if (!d) delta.set(own, (d = new Float64Array(3)));
        const o = 3 * own;
        const q = 3 * other;
        addMvpDelta(this.mvp, pos[q] - pos[o], pos[q + 1] - pos[o + 1], pos[q + 2] - pos[o + 2],
          vel[q] - vel[o], vel[q + 1] - vel[o + 1], vel[q + 2] - vel[o + 2], c.tcpa, c.tin, sign === 1, d);
        let list = against.get(own);
        if (!list) against.set(own, (list = []));
        list.push(flying[other].id);
      }
    }

    const resolutions: ConflictResolution[] = [];
    for (const [i, d] of [...delta].sort((p, q) => p[0] - q[0])) {
      const a = flying[i];
      const v = [a.state.velocity[0] + d[0], a.state.velocity[1] + d[1], a.state.velocity[2] + d[2]];
      const p = vehicleParams(a.type);
      const h = Math.hypot(a.state.velocity[0], a.state.velocity[1]);
      clampVelocity(v, p.maxSpeed, maxClimb(p, h), maxDescent(p, h));
      const velocity: Vec3 = [round(v[0]), round(v[1]), round(v[2])];
      const names = against.get(i)!;
      let r = this.resolving.get(a.id);
      if (!r) this.resolving.set(a.id, (r = { against: new Set() }));
      for (const other of names) r.against.add(other);
      this.bus.sendCommand({ agentId: a.id, command: { kind: 'velocity', velocity }, issuedBy: this.bus.ownerId });
      this.stats.resolutionCommands++;
      this.everResolved.add(a.id);
      resolutions.push({ agentId: a.id, velocity, delta: [round(d[0]), round(d[1]), round(d[2])], against: names });
    }
    this.stats.resolvedAgents = this.everResolved.size;

    const resuming = this.resume(flying, inConflict);
    const any = conflicts.length > 0 || resolutions.length > 0 || resuming.length > 0;
    if (!any && !this.lastHadConflicts) return null;
    this.lastHadConflicts = conflicts.length > 0;
    const advisory: ConflictAdvisory = {
      issuedBy: this.bus.ownerId,
      t: Math.round(now * 1000),
      rpz: this.options.rpz,
      hpz: this.options.hpz,
      lookahead: this.options.lookahead,
      conflicts,
      resolutions,
      resuming,
    };
    this.stats.advisories++;
    this.publish(advisory);
    return advisory;
  }

  /** Agents in resolution with nothing left ahead: horizontally past CPA with each, and no loss. */
  private resume(flying: readonly TrafficAgentView[], inConflict: ReadonlySet<number>): string[] {
    const index = new Map(flying.map((a, i) => [a.id, i]));
    const out: string[] = [];
    for (const [id, r] of [...this.resolving].sort((p, q) => (p[0] < q[0] ? -1 : 1))) {
      const i = index.get(id);
      if (i === undefined) {
        this.resolving.delete(id);
        continue;
      }
      if (inConflict.has(i)) continue;
      const own = flying[i].state;
      let clear = true;
      for (const otherId of r.against) {
        const j = index.get(otherId);
        if (j === undefined) continue;
        const other = flying[j].state;
        const rx = other.position[0] - own.position[0];
        const ry = other.position[1] - own.position[1];
        const vx = other.velocity[0] - own.velocity[0];
        const vy = other.velocity[1] - own.velocity[1];
        const closing = rx * vx + ry * vy < 0;
        const near = Math.hypot(rx, ry) < this.options.rpz * this.options.resofach && Math.abs(other.position[2] - own.position[2]) < this.options.hpz;
        if (closing || near) {
          clear = false;
          break;
        }
      }
      if (!clear) continue;
      this.resolving.delete(id);
      const command = this.routeFrom(id, own.position);
      if (command) {
        this.bus.sendCommand({ agentId: id, command, issuedBy: this.bus.ownerId });
        this.stats.resumeCommands++;
      }
      out.push(id);
    }
    return out;
  }

  /** The agent's route from where it is now: the rest of its waypoints, direct to the next one. */
  private routeFrom(id: string, position: Vec3): Command | null {
    const route = this.routes.get(id);
    if (!route) return null;
    if (route.kind !== 'waypoints') return route;
    const k = resumeIndex(route.waypoints, position);
    const waypoints = route.loop ? [...route.waypoints.slice(k), ...route.waypoints.slice(0, k)] : route.waypoints.slice(k);
    return { ...route, waypoints };
  }
}

const round = (x: number): number => Math.round(x * 1000) / 1000;
