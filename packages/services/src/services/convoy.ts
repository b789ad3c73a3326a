import type { ConvoyComms, ConvoyParams, ConvoyPlan, NoFlyZone, Vec3 } from '@cam/protocol';
import { DEFAULT_CONVOY_PARAMS } from '@cam/sim';
import { reroute } from '../geometry/reroute';
import { arcLengths, pointAt, project, slice } from '../geometry/route';
import type { ServiceBus } from './bus';
import { zoneToObstacle } from './zones';

// The convoy service: forms convoys, publishes their plans, and replans a convoy's route around no-fly zones
// on the route ahead (and back onto the nominal route once they are lifted). The members fly the N-convoy
// model on their owners' side; the service only decides where the convoy goes.

export interface ConvoyServiceOptions {
  /** Safety buffer around every zone, metres; should exceed the convoy's radius. */
  buffer: number;
  /** Where a detour leaves and rejoins the route, metres before and after the zone (default: buffer). */
  approach?: number;
  /** Go back to the nominal route when the zones are lifted (default true). */
  returnToNominal?: boolean;
  /** A convoy has arrived when its leader is this close to the route's end, metres (default 100). */
  arrivalRadius?: number;
}

export interface FormConvoy {
  id: string;
  leaderId: string;
  members: string[];
  route: Vec3[];
  speed: number;
  params?: Partial<ConvoyParams>;
  /** The links between members (absent: perfect links); carried by the plan to every member's owner. */
  comms?: ConvoyComms;
}

/** One replan, for the report: when, why and the route's new length. */
export interface ReplanRecord {
  convoyId: string;
  t: number;
  revision: number;
  status: ConvoyPlan['status'];
  avoiding: string[];
  routeLength: number;
}

interface Managed {
  plan: ConvoyPlan;
  /** Progress of the leader along the nominal route, metres (only grows). */
  progress: number;
  arrivalRadius: number;
}

export class ConvoyService {
  private readonly convoys = new Map<string, Managed>();
  private readonly zones = new Map<string, NoFlyZone>();
  readonly replans: ReplanRecord[] = [];

  constructor(private readonly bus: ServiceBus, private readonly options: ConvoyServiceOptions) {}

  plans(): ConvoyPlan[] {
    return [...this.convoys.values()].map((m) => m.plan);
  }

  /** Forms a convoy: publishes its plan and puts every member under convoy control. */
  form(spec: FormConvoy): ConvoyPlan {
    if (this.convoys.has(spec.id)) throw new Error(`convoy ${spec.id}: already formed`);
    if (!spec.members.includes(spec.leaderId)) throw new Error(`convoy ${spec.id}: leader ${spec.leaderId} is not a member`);
    const plan: ConvoyPlan = {
      id: spec.id,
      leaderId: spec.leaderId,
      members: [...spec.members],
      nominalRoute: spec.route.map((p) => [...p] as Vec3),
      route: spec.route.map((p) => [...p] as Vec3),
      revision: 0,
      params: { ...DEFAULT_CONVOY_PARAMS, ...spec.params },
      speed: spec.speed,
      status: 'enroute',
      ...(spec.comms ? { comms: spec.comms } : {}),
    };
    this.convoys.set(spec.id, { plan, progress: 0, arrivalRadius: this.options.arrivalRadius ?? 100 });
    // Whoever forms it publishes the first plan; replans come from the lease holder alone.
    this.bus.leases?.want('convoy', spec.id);
    this.bus.publishConvoyPlan(plan);
    for (const agentId of plan.members) {
      this.bus.sendCommand({ agentId, command: { kind: 'convoy', convoyId: plan.id }, issuedBy: this.bus.ownerId });
    }
    this.record(plan);
    // Zones already active when the convoy forms count too.
    if (this.zones.size > 0) this.replan(this.convoys.get(spec.id)!);
    return plan;
  }

  /** Takes over replanning of a plan someone else formed (seen on the ConvoyPlan topic). */
  manage(plan: ConvoyPlan): void {
    const known = this.convoys.get(plan.id);
    if (known && known.plan.revision >= plan.revision) return;
    this.convoys.set(plan.id, { plan, progress: known?.progress ?? 0, arrivalRadius: this.options.arrivalRadius ?? 100 });
    if (plan.status === 'arrived' || plan.status === 'disbanded') this.bus.leases?.drop('convoy', plan.id);
    else this.bus.leases?.want('convoy', plan.id);
    if (!known && this.zones.size > 0) this.replan(this.convoys.get(plan.id)!);
  }

  /** A zone was published or lifted: replan every convoy whose route ahead it touches (or touched). */
  onZone(zone: NoFlyZone): void {
    if (zone.active) this.zones.set(zone.id, zone);
    else if (!this.zones.delete(zone.id)) return;
    for (const managed of this.convoys.values()) {
      const affected = zone.active || (managed.plan.avoiding ?? []).includes(zone.id);
      if (affected) this.replan(managed);
    }
  }

  /** Periodic: follows the leaders' progress and marks arrivals. */
  tick(): void {
    for (const managed of this.convoys.values()) {
      const { plan } = managed;
      if (plan.status === 'arrived' || plan.status === 'disbanded') continue;
      const leader = this.bus.state(plan.leaderId);
      if (!leader) continue;
      managed.progress = project(plan.nominalRoute, leader.position, managed.progress);
      const end = plan.route[plan.route.length - 1];
      if (Math.hypot(leader.position[0] - end[0], leader.position[1] - end[1], leader.position[2] - end[2]) <= managed.arrivalRadius) {
        this.publish(managed, { ...plan, status: 'arrived', revision: plan.revision + 1 });
      }
    }
  }

  private replan(managed: Managed): void {
    const { plan } = managed;
    if (plan.status === 'arrived' || plan.status === 'disbanded') return;
    const origin = this.bus.origin;
    const obstacles = [...this.zones.values()].map((z) => zoneToObstacle(z, origin));
    // Plan from where the leader is now: its position, then the nominal route from its progress on.
    const leader = this.bus.state(plan.leaderId);
    const nominal = plan.nominalRoute;
    const lengths = arcLengths(nominal);
    const total = lengths[lengths.length - 1];
    if (leader) managed.progress = project(nominal, leader.position, managed.progress, lengths);
    const ahead = slice(nominal, managed.progress, total, lengths);
    const start = leader ? leader.position : pointAt(nominal, managed.progress, lengths).point;
    const gap = Math.hypot(start[0] - ahead[0][0], start[1] - ahead[0][1]);
    const base: Vec3[] = gap > 1 ? [[...start] as Vec3, ...ahead] : [[...start] as Vec3, ...ahead.slice(1)];
    if (base.length < 2) return;
    let result;
    try {
      result = reroute(base, obstacles, { buffer: this.options.buffer, approach: this.options.approach });
    } catch (err) {
      this.bus.warn(`convoy ${plan.id}: replanning failed: ${(err as Error).message}`);
      return;
    }
    if (result.endBlocked) this.bus.warn(`convoy ${plan.id}: the route's end lies inside a no-fly zone`);
    const wasAvoiding = (plan.avoiding ?? []).length > 0;
    if (!result.changed) {
      // Nothing in the way. Leave the plan alone unless it avoided zones that are now gone.
      if (!wasAvoiding || this.options.returnToNominal === false) return;
    }
    if (result.changed && sameIds(result.avoiding, plan.avoiding ?? []) && this.stillClear(plan.route, obstacles)) return;
    this.publish(managed, {
      ...plan,
      route: result.route,
      revision: plan.revision + 1,
      status: result.changed ? 'rerouted' : 'enroute',
      avoiding: result.avoiding,
    });
  }

  /** Whether the current route ahead already avoids every zone (then a new zone elsewhere needs no replan). */
  private stillClear(route: Vec3[], obstacles: ReturnType<typeof zoneToObstacle>[]): boolean {
    return !reroute(route, obstacles, { buffer: this.options.buffer * 0.999, approach: this.options.approach }).changed;
  }

  private publish(managed: Managed, plan: ConvoyPlan): void {
    // Several instances follow the convoy; only the lease holder replans it.
    const leases = this.bus.leases;
    if (leases && !leases.holds('convoy', plan.id)) return;
    managed.plan = plan;
    this.bus.publishConvoyPlan(plan);
    this.record(plan);
  }

  private record(plan: ConvoyPlan): void {
    const lengths = arcLengths(plan.route);
    this.replans.push({
      convoyId: plan.id,
      t: this.bus.now(),
      revision: plan.revision,
      status: plan.status,
      avoiding: plan.avoiding ?? [],
      routeLength: lengths[lengths.length - 1],
    });
  }
}

function sameIds(a: readonly string[], b: readonly string[]): boolean {
  return a.length === b.length && a.every((x, i) => x === b[i]);
}
