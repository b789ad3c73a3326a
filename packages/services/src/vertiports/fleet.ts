import type { Command, Vec3, VertiportSite, VertiportSlot } from '@cam/protocol';
import { Rng } from '@cam/sim';
import { toHubMs, type FleetBus } from './bus';
import { distance, holdingCircle, horizontal, siteFrame, standPosition, type SiteFrame } from './geometry';

// The vehicle side of the vertiport procedure: an air-taxi operator that flies trips between vertiports.
// Each taxi asks for a departure slot ahead of its passengers' time, lifts off at its slot, asks for a
// landing slot at its destination as it leaves, flies to the destination's approach fix, holds there if it
// is early, flies the final approach to arrive over its pad at its slot start, lands, and moves off the pad
// to a parking stand. Everything is flown with the ordinary commands (waypoints, hold, land), so any owner
// of the taxis (a tab, the headless worker, the runner) flies them unchanged; this operator only needs the
// right to command them and to ask for slots.
//
// Procedure heights: hover-taxi between stand and pad at 8 m; a departure climbs to 40 m over its pad before
// it turns for the departure fix; an arrival reaches its pad at 30 m and starts its descent at slot start.
// Holding pattern: a circle of the vertiport's `holding.radius` around the approach fix (eight waypoints,
// flown counter-clockwise as a loop) at the fix's height plus `holdLevel x holding.spacing`; a taxi leaves it
// when the final approach from where it is would bring it over the pad at its slot start.

export interface FleetTaxi {
  id: string;
  /** Where it starts, parked on a stand. */
  home: string;
  /** Starts airborne where it is instead, its first leg a landing at this vertiport. */
  arriving?: boolean;
}

export interface TaxiFleetOptions {
  sites: readonly VertiportSite[];
  taxis: readonly FleetTaxi[];
  seed: number;
  /** Seconds between a landing and the taxi's next passengers being ready, uniform in [min, max]. */
  turnaround: [number, number];
  /** Seconds ahead of the passengers' time at which the departure slot is asked for, uniform in [min, max]. */
  lead: [number, number];
  /** First passengers ready within this many seconds of the start, uniform. */
  firstWithin: number;
  cruiseSpeed: number;
  /** Final approach speed (fix to pad), m/s. */
  approachSpeed: number;
  /** Seconds on the pad after touchdown before moving to the stand. */
  dwell: number;
  /** A taxi predicted this many seconds past its slot start asks again (a late arrival). */
  lateAfter: number;
  /** Procedure heights over the pad, m: arrival (descent starts there), departure climb, hover-taxi (defaults 30, 40, 8). */
  heights?: { final: number; climb: number; taxi: number };
  /** Metres from the vertiport's reference point to its first row of stands (default 80). */
  standOffset?: number;
}

type Phase =
  | 'arriving' | 'parked' | 'asked-departure' | 'to-pad' | 'climb-out' | 'enroute' | 'holding' | 'final' | 'descending' | 'on-pad' | 'to-stand' | 'parking';

interface Taxi {
  id: string;
  phase: Phase;
  at: string;
  stand: number;
  readyAt: number;
  askAt: number;
  trip: number;
  dest?: string;
  destStand?: number;
  departure?: VertiportSlot;
  landing?: VertiportSlot;
  holdLevel?: number;
  holdSince?: number;
  /** Seconds held so far on this arrival. */
  held: number;
  /** On the final approach: past the approach fix. */
  passedFix?: boolean;
  until?: number;
  lastAsk?: number;
}

/** What the taxis did at one vertiport. */
export interface FleetTally {
  /** Seconds each landing spent in the holding pattern, all its holds together (0 for those that did not hold). */
  holds: number[];
  /** Re-requests of taxis that would have missed their slot. */
  lateRequests: number;
}

const SPEED_MARGIN = 1.15;
/** Vertical rates the time estimates assume (a VTOL's hover limits, the slowest it climbs or descends), m/s. */
const DESCENT_RATE = 2.5;
const CLIMB_RATE = 4;

/** Seconds to fly from a to b at `speed`, or longer if the height change takes longer. */
function legTime(a: Vec3, b: Vec3, speed: number): number {
  const dz = b[2] - a[2];
  return Math.max(horizontal(a, b) / speed, dz < 0 ? -dz / DESCENT_RATE : dz / CLIMB_RATE);
}

export class TaxiFleet {
  private readonly taxis = new Map<string, Taxi>();
  private readonly sites = new Map<string, { site: VertiportSite; frame: SiteFrame }>();
  private readonly rng: Rng;
  private readonly tallies = new Map<string, FleetTally>();
  /** Stands taken at each vertiport (parked there, or reserved by a taxi flying there). */
  private readonly stands = new Map<string, Set<number>>();

  constructor(private readonly bus: FleetBus, private readonly options: TaxiFleetOptions) {
    if (options.sites.length < 2) throw new Error('TaxiFleet: sites: trips need at least two vertiports');
    this.rng = new Rng((options.seed ^ 0x5bd1e995) >>> 0);
    for (const site of options.sites) {
      this.sites.set(site.id, { site, frame: siteFrame(site, bus.origin) });
      this.tallies.set(site.id, { holds: [], lateRequests: 0 });
      this.stands.set(site.id, new Set());
    }
    const now = bus.now();
    for (const t of options.taxis) {
      if (!this.sites.has(t.home)) throw new Error(`TaxiFleet: taxis: ${t.id}: no vertiport '${t.home}'`);
      const stand = this.takeStand(t.home);
      const readyAt = now + this.rng.range(0, options.firstWithin);
      const taxi: Taxi = { id: t.id, phase: 'parked', at: t.home, stand, readyAt, askAt: readyAt - this.lead(), trip: 0, held: 0 };
      if (t.arriving) Object.assign(taxi, { phase: 'arriving', dest: t.home, destStand: stand });
      this.taxis.set(t.id, taxi);
    }
  }

  /** Where each taxi parked at the start is (world ENU): on its stand. */
  startPositions(): Map<string, Vec3> {
    return new Map([...this.taxis.values()].filter((t) => t.phase === 'parked').map((t) => [t.id, this.stand(this.sites.get(t.at)!.frame, t.stand)]));
  }

  private stand(frame: SiteFrame, k: number): Vec3 {
    return standPosition(frame, k, this.options.standOffset);
  }

  tally(vertiportId: string): FleetTally | undefined {
    return this.tallies.get(vertiportId);
  }

  phase(id: string): Phase | undefined {
    return this.taxis.get(id)?.phase;
  }

  /** A slot message from the vertiport service. */
  onSlot(slot: VertiportSlot): void {
    const t = this.taxis.get(slot.agentId);
    if (!t) return;
    if (slot.status === 'refused') {
      this.bus.warn(`${t.id}: slot ${slot.requestId} refused: ${slot.reason ?? ''}`);
      return;
    }
    if (slot.status !== 'assigned') return;
    if (slot.operation === 'departure' && slot.requestId === this.requestId(t, 'departure')) t.departure = slot;
    if (slot.operation === 'landing' && slot.requestId === this.requestId(t, 'landing')) {
      t.landing = slot;
      if (slot.holdLevel !== undefined && t.phase !== 'holding') t.holdLevel = slot.holdLevel;
    }
  }

  tick(): void {
    const now = this.bus.now();
    for (const t of this.taxis.values()) this.step(t, now);
  }

  private step(t: Taxi, now: number): void {
    const state = this.bus.state(t.id);
    if (!state) return;
    const here = this.sites.get(t.at)!;
    const pos = state.position;
    const h = this.options.heights ?? { final: 30, climb: 40, taxi: 8 };
    switch (t.phase) {
      case 'arriving': {
        const there = this.sites.get(t.dest!)!;
        this.command(t, { kind: 'waypoints', waypoints: [there.frame.approachFix], speed: this.options.cruiseSpeed });
        this.ask(t, t.dest!, 'landing', now + legTime(pos, there.frame.approachFix, this.options.cruiseSpeed) * SPEED_MARGIN + this.finalTime(there, there.frame.approachFix, t) * SPEED_MARGIN);
        t.phase = 'enroute';
        return;
      }
      case 'parked':
        if (now >= t.askAt) {
          this.ask(t, t.at, 'departure', t.readyAt);
          t.phase = 'asked-departure';
        }
        return;
      case 'asked-departure': {
        const slot = t.departure;
        if (!slot?.start || !slot.padId || now * 1000 < slot.start) return;
        const pad = here.frame.pads.get(slot.padId)!;
        const stand = this.stand(here.frame, t.stand);
        this.command(t, { kind: 'waypoints', waypoints: [[stand[0], stand[1], stand[2] + h.taxi], [pad[0], pad[1], pad[2] + h.taxi]], speed: 6, tolerance: 1.5 });
        t.phase = 'to-pad';
        return;
      }
      case 'to-pad': {
        const pad = here.frame.pads.get(t.departure!.padId!)!;
        if (distance(pos, [pad[0], pad[1], pad[2] + h.taxi]) > 2) return;
        this.stands.get(t.at)!.delete(t.stand);
        const dest = this.pickDestination(t.at);
        const there = this.sites.get(dest)!;
        t.dest = dest;
        t.destStand = this.takeStand(dest);
        t.landing = undefined;
        const route: Vec3[] = [[pad[0], pad[1], pad[2] + h.climb], here.frame.departureFix, there.frame.approachFix];
        this.command(t, { kind: 'waypoints', waypoints: route, speed: this.options.cruiseSpeed });
        // Ask for the landing slot as it leaves: the eta is this route at cruise plus the final approach.
        const eta = now + this.flightTime([pos, ...route]) + this.finalTime(there, there.frame.approachFix, t) * SPEED_MARGIN;
        this.ask(t, dest, 'landing', eta);
        t.phase = 'climb-out';
        return;
      }
      case 'climb-out':
      case 'enroute': {
        const there = this.sites.get(t.dest!)!;
        t.phase = 'enroute';
        const toFix = horizontal(pos, there.frame.approachFix);
        const slot = t.landing;
        if (slot?.start) {
          const eta = now + (toFix / this.options.cruiseSpeed + this.finalTime(there, there.frame.approachFix, t)) * SPEED_MARGIN;
          if (eta * 1000 > slot.start + this.options.lateAfter * 1000) this.late(t, eta, now);
        }
        if (toFix > 40) return;
        if (slot?.start && this.mayLeaveHold(t, there, pos, now)) this.final(t, there);
        else this.hold(t, there, now);
        return;
      }
      case 'holding': {
        const there = this.sites.get(t.dest!)!;
        if (t.landing?.start && this.mayLeaveHold(t, there, pos, now)) {
          t.held += now - (t.holdSince ?? now);
          t.holdSince = undefined;
          this.final(t, there);
        }
        return;
      }
      case 'final': {
        const there = this.sites.get(t.dest!)!;
        const slot = t.landing!;
        const pad = there.frame.pads.get(slot.padId!)!;
        const over: Vec3 = [pad[0], pad[1], pad[2] + h.final];
        const d = distance(pos, over);
        // Down only at its slot start, and only onto a pad no other taxi of this operator is still on.
        if (d <= 4 && now * 1000 >= slot.start! && this.padClear(t, pad)) {
          this.command(t, { kind: 'land' });
          t.phase = 'descending';
          return;
        }
        if (horizontal(pos, there.frame.approachFix) < 15) t.passedFix = true;
        const remaining = (t.passedFix ? legTime(pos, over, this.options.approachSpeed) : this.finalTime(there, pos, t)) * SPEED_MARGIN;
        if ((now + remaining) * 1000 > slot.start! + this.options.lateAfter * 1000) this.late(t, now + remaining, now);
        // Moved a long way later (a revision or a late arrival): wait in the hold again, not over the pad.
        if (slot.start! - now * 1000 > (remaining + 60) * 1000) this.hold(t, there, now);
        return;
      }
      case 'descending':
        if (state.mode !== 'landed') return;
        this.tallies.get(t.dest!)!.holds.push(t.held);
        t.held = 0;
        t.until = now + this.options.dwell;
        t.at = t.dest!;
        t.stand = t.destStand!;
        t.phase = 'on-pad';
        return;
      case 'on-pad': {
        if (now < t.until!) return;
        const pad = here.frame.pads.get(t.landing!.padId!)!;
        const stand = this.stand(here.frame, t.stand);
        this.command(t, { kind: 'waypoints', waypoints: [[pad[0], pad[1], pad[2] + h.taxi], [stand[0], stand[1], stand[2] + h.taxi]], speed: 6, tolerance: 1.5 });
        t.phase = 'to-stand';
        return;
      }
      case 'to-stand': {
        const stand = this.stand(here.frame, t.stand);
        if (distance(pos, [stand[0], stand[1], stand[2] + h.taxi]) > 2) return;
        this.command(t, { kind: 'land' });
        t.phase = 'parking';
        return;
      }
      case 'parking':
        if (state.mode !== 'landed') return;
        t.trip++;
        t.departure = undefined;
        t.readyAt = now + this.rng.range(this.options.turnaround[0], this.options.turnaround[1]);
        t.askAt = Math.max(now, t.readyAt - this.lead());
        t.phase = 'parked';
        return;
    }
  }

  /** No other taxi within 15 m of the pad centre and below the final approach height over it. */
  private padClear(t: Taxi, pad: Vec3): boolean {
    const final = this.options.heights?.final ?? 30;
    for (const other of this.taxis.values()) {
      if (other === t) continue;
      const s = this.bus.state(other.id);
      if (s && horizontal(s.position, pad) < 15 && s.position[2] - pad[2] < final - 1) return false;
    }
    return true;
  }

  private hold(t: Taxi, there: { site: VertiportSite; frame: SiteFrame }, now: number): void {
    if (t.phase === 'holding') return;
    if (t.holdSince === undefined) t.holdSince = now;
    this.command(t, { kind: 'waypoints', waypoints: holdingCircle(there.frame, there.site, t.holdLevel ?? 0), loop: true, speed: this.options.approachSpeed });
    t.phase = 'holding';
  }

  private final(t: Taxi, there: { site: VertiportSite; frame: SiteFrame }): void {
    t.passedFix = false;
    const pad = there.frame.pads.get(t.landing!.padId!)!;
    const fix = there.frame.approachFix;
    const final = this.options.heights?.final ?? 30;
    this.command(t, { kind: 'waypoints', waypoints: [fix, [pad[0], pad[1], pad[2] + final]], speed: this.options.approachSpeed, tolerance: 3 });
    t.phase = 'final';
  }

  /** True when flying the final approach from here now brings it over its pad no earlier than its slot start. */
  private mayLeaveHold(t: Taxi, there: { site: VertiportSite; frame: SiteFrame }, pos: Vec3, now: number): boolean {
    return (now + this.finalTime(there, pos, t) * SPEED_MARGIN) * 1000 >= t.landing!.start!;
  }

  /** Seconds from `from` over the approach fix to 30 m over the pad, at approach speed. */
  private finalTime(there: { site: VertiportSite; frame: SiteFrame }, from: Vec3, t: Taxi): number {
    const fix = there.frame.approachFix;
    const pad = t.landing?.padId ? there.frame.pads.get(t.landing.padId)! : there.frame.center;
    const over: Vec3 = [pad[0], pad[1], pad[2] + (this.options.heights?.final ?? 30)];
    return legTime(from, fix, this.options.approachSpeed) + legTime(fix, over, this.options.approachSpeed);
  }

  private flightTime(route: Vec3[]): number {
    let time = 0;
    for (let i = 1; i < route.length; i++) time += legTime(route[i - 1], route[i], this.options.cruiseSpeed);
    return time * SPEED_MARGIN + 10;
  }

  private late(t: Taxi, eta: number, now: number): void {
    if (t.lastAsk !== undefined && now - t.lastAsk < 10) return;
    this.tallies.get(t.dest!)!.lateRequests++;
    this.ask(t, t.dest!, 'landing', eta);
  }

  private ask(t: Taxi, vertiportId: string, operation: 'landing' | 'departure', eta: number): void {
    t.lastAsk = this.bus.now();
    this.bus.requestVertiportSlot({ requestId: this.requestId(t, operation), agentId: t.id, vertiportId, operation, eta: toHubMs(eta) });
  }

  private requestId(t: Taxi, operation: 'landing' | 'departure'): string {
    return `${t.id}-trip-${t.trip}-${operation}`;
  }

  private command(t: Taxi, command: Command): void {
    this.bus.sendCommand({ agentId: t.id, command, issuedBy: this.bus.ownerId });
  }

  private lead(): number {
    return this.rng.range(this.options.lead[0], this.options.lead[1]);
  }

  private pickDestination(from: string): string {
    const others = [...this.sites.keys()].filter((id) => id !== from);
    return others[this.rng.int(others.length)];
  }

  private takeStand(vertiportId: string): number {
    const taken = this.stands.get(vertiportId)!;
    let k = 0;
    while (taken.has(k)) k++;
    taken.add(k);
    return k;
  }
}
