import type { Vertiport, VertiportPad, VertiportQueueEntry, VertiportSite, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';
import { toHubMs, type VertiportBus } from './bus';
import { FcfsScheduler } from './fcfs';
import { horizontal, siteFrame, type SiteFrame } from './geometry';
import { RollingHorizonScheduler } from './rollingHorizon';
import type { SchedulingPolicy, Slot, SlotScheduler } from './schedule';

// The vertiport service: announces its vertiports, answers slot requests with pads and times from one
// scheduler per vertiport (the policy chosen by configuration), revises open slots, marks slots completed
// when they end, and republishes each vertiport (pad status, queue) on every change and every few seconds
// (the hub keeps no vertiport, so late subscribers catch up from the next publication).

export interface VertiportServiceOptions {
  sites: readonly VertiportSite[];
  policy: SchedulingPolicy;
  /** Rolling horizon: seconds before its start at which a slot freezes (default 120). */
  horizon?: number;
  /** Rolling horizon: open requests searched per re-sequencing (default 8). */
  window?: number;
  /** Rolling horizon: positions a request may move from eta order (default 2). */
  maxShift?: number;
  /** Republish each vertiport at least this often, seconds (default 2). */
  republish?: number;
}

/** What one vertiport did: the report's figures come from these. */
export interface VertiportTally {
  landings: number;
  departures: number;
  /** Slot-seconds of pad occupancy, completed slots and the running part of open ones. */
  occupiedSeconds: number;
  /** start - eta of every served slot, seconds. */
  delays: number[];
  longestQueue: number;
  refused: number;
  cancelled: number;
  /** Every served slot, for the overlap check. */
  served: Slot[];
}

interface Port {
  site: VertiportSite;
  frame: SiteFrame;
  scheduler: SlotScheduler;
  closed: boolean;
  /** Holding level of each landing request not yet started. */
  levels: Map<string, number>;
  completed: Set<string>;
  tally: VertiportTally;
  lastPublished: string;
  publishedAt: number;
}

export class VertiportService {
  private readonly ports = new Map<string, Port>();
  private readonly requests = new Map<string, VertiportSlotRequest>();

  constructor(private readonly bus: VertiportBus, private readonly options: VertiportServiceOptions) {
    for (const site of options.sites) this.add(site);
  }

  get policy(): SchedulingPolicy {
    return this.options.policy;
  }

  /** Takes on a vertiport (configured, or announced by an operator); an existing id keeps its schedule. */
  add(site: VertiportSite): void {
    if (this.ports.has(site.id)) return;
    const pads = site.pads.map((p) => ({ id: p.id }));
    const scheduler = this.options.policy === 'fcfs'
      ? new FcfsScheduler(pads)
      : new RollingHorizonScheduler(pads, { horizon: this.options.horizon, window: this.options.window, maxShift: this.options.maxShift });
    this.ports.set(site.id, {
      site,
      frame: siteFrame(site, this.bus.origin),
      scheduler,
      closed: false,
      levels: new Map(),
      completed: new Set(),
      tally: { landings: 0, departures: 0, occupiedSeconds: 0, delays: [], longestQueue: 0, refused: 0, cancelled: 0, served: [] },
      lastPublished: '',
      publishedAt: -Infinity,
    });
    this.publish(this.ports.get(site.id)!, true);
  }

  /** A Vertiport seen on the hub: another publisher's new vertiport is taken on; ours are ignored. */
  onVertiport(v: Vertiport): void {
    if (v.issuedBy === this.bus.ownerId) return;
    const port = this.ports.get(v.id);
    if (!v.active) {
      if (port) this.bus.warn(`vertiport ${v.id}: removal by ${v.issuedBy ?? 'someone'} ignored; it is scheduled here`);
      return;
    }
    if (port) return;
    this.add({
      id: v.id, name: v.name, position: v.position, pads: v.pads.map((p) => ({ id: p.id, position: p.position })),
      approachFix: v.approachFix, departureFix: v.departureFix, holding: v.holding,
      landingOccupancy: v.landingOccupancy, departureOccupancy: v.departureOccupancy,
    });
  }

  onRequest(request: VertiportSlotRequest): void {
    const now = this.bus.now();
    const port = this.ports.get(request.vertiportId);
    const refuse = (reason: string) => {
      if (port) port.tally.refused++;
      this.bus.publishVertiportSlot({ requestId: request.requestId, agentId: request.agentId, vertiportId: request.vertiportId, operation: request.operation, status: 'refused', eta: request.eta, revision: 0, frozen: true, reason });
    };
    if (!port) return refuse(`VertiportSlotRequest: vertiportId: no vertiport '${request.vertiportId}'`);
    const known = this.requests.get(request.requestId);
    if (known && (known.agentId !== request.agentId || known.vertiportId !== request.vertiportId)) {
      return refuse(`VertiportSlotRequest: requestId: '${request.requestId}' belongs to ${known.agentId} at ${known.vertiportId}`);
    }
    if (request.cancel) {
      const had = port.scheduler.slot(request.requestId) ?? (port.scheduler.waiting().includes(request.requestId) ? undefined : null);
      if (had === null && !known) return refuse(`VertiportSlotRequest: requestId: no request '${request.requestId}' to cancel`);
      this.requests.delete(request.requestId);
      port.levels.delete(request.requestId);
      port.tally.cancelled++;
      const changed = port.scheduler.cancel(request.requestId, now);
      this.bus.publishVertiportSlot({ requestId: request.requestId, agentId: request.agentId, vertiportId: port.site.id, operation: request.operation, status: 'cancelled', eta: request.eta, revision: (had?.revision ?? 0) + 1, frozen: true, reason: 'withdrawn by the requester' });
      this.announce(port, changed);
      this.publish(port, false);
      return;
    }
    if (port.closed) return refuse(`vertiport ${port.site.id} is closed`);
    this.requests.set(request.requestId, request);
    const occupancy = request.operation === 'landing' ? port.site.landingOccupancy : port.site.departureOccupancy;
    const changed = port.scheduler.request(
      { requestId: request.requestId, agentId: request.agentId, operation: request.operation, eta: request.eta / 1000, occupancy, ...(request.group ? { group: request.group } : {}) },
      now,
    );
    if (!port.scheduler.slot(request.requestId) && !port.scheduler.waiting().includes(request.requestId)) {
      this.requests.delete(request.requestId);
      return refuse(`vertiport ${port.site.id} has no open pad`);
    }
    this.announce(port, changed);
    this.publish(port, false);
  }

  /** Time passes: freezes and re-sequences, completes ended slots, republishes what changed. */
  tick(): void {
    const now = this.bus.now();
    for (const port of this.ports.values()) {
      this.announce(port, port.scheduler.tick(now));
      for (const s of port.scheduler.slots()) {
        if (s.end <= now && !port.completed.has(s.requestId)) this.complete(port, s);
        if (s.start <= now) port.levels.delete(s.requestId);
      }
      for (const gone of port.scheduler.forget(now - 60)) port.completed.delete(gone.requestId);
      const queue = this.queue(port, now).length;
      if (queue > port.tally.longestQueue) port.tally.longestQueue = queue;
      this.publish(port, false);
    }
  }

  vertiports(): Vertiport[] {
    const now = this.bus.now();
    return [...this.ports.values()].map((p) => this.describe(p, now));
  }

  /** Per vertiport id, what it did; open slots count their occupancy up to now. */
  tallies(): Map<string, VertiportTally & { site: VertiportSite }> {
    const now = this.bus.now();
    return new Map([...this.ports.values()].map((p) => {
      const running = p.scheduler.slots().filter((s) => !p.completed.has(s.requestId) && s.start < now);
      const open = running.reduce((sum, s) => sum + Math.min(now, s.end) - s.start, 0);
      return [p.site.id, { ...p.tally, occupiedSeconds: p.tally.occupiedSeconds + open, served: [...p.tally.served, ...running], site: p.site }] as const;
    }));
  }

  private complete(port: Port, s: Slot): void {
    port.completed.add(s.requestId);
    this.requests.delete(s.requestId);
    if (s.operation === 'landing') port.tally.landings++;
    else port.tally.departures++;
    port.tally.occupiedSeconds += s.end - s.start;
    port.tally.delays.push(s.start - s.eta);
    port.tally.served.push(s);
    this.bus.publishVertiportSlot({ ...this.slotMessage(port, s), status: 'completed' });
  }

  private announce(port: Port, changed: Slot[]): void {
    for (const s of changed) {
      if (s.operation === 'landing' && !port.levels.has(s.requestId)) {
        const taken = new Set(port.levels.values());
        let level = 0;
        while (taken.has(level) && level < port.site.holding.levels - 1) level++;
        port.levels.set(s.requestId, level);
      }
      this.bus.publishVertiportSlot(this.slotMessage(port, s));
    }
  }

  private slotMessage(port: Port, s: Slot): VertiportSlot {
    const level = port.levels.get(s.requestId);
    return {
      requestId: s.requestId, agentId: s.agentId, vertiportId: port.site.id, operation: s.operation, status: 'assigned',
      padId: s.padId, start: toHubMs(s.start), end: toHubMs(s.end), eta: toHubMs(s.eta), delay: Math.max(0, s.start - s.eta),
      ...(level !== undefined ? { holdLevel: level } : {}), revision: s.revision, frozen: s.frozen,
    };
  }

  private queue(port: Port, now: number): VertiportQueueEntry[] {
    return port.scheduler.slots().filter((s) => s.end > now).map((s) => {
      const state = this.bus.state(s.agentId);
      const holding = s.operation === 'landing' && s.start > now && !!state && horizontal(state.position, port.frame.approachFix) <= port.site.holding.radius + 60;
      return { agentId: s.agentId, operation: s.operation, padId: s.padId, start: toHubMs(s.start), holding };
    });
  }

  private describe(port: Port, now: number): Vertiport {
    const slots = port.scheduler.slots();
    const pads: VertiportPad[] = port.site.pads.map((p) => {
      const mine = slots.filter((s) => s.padId === p.id && s.end > now);
      const current = mine.find((s) => s.start <= now);
      const next = mine.find((s) => s.start > now);
      if (port.closed) return { id: p.id, position: p.position, status: 'closed' };
      if (current) return { id: p.id, position: p.position, status: 'occupied', agentId: current.agentId, until: toHubMs(current.end) };
      if (next) return { id: p.id, position: p.position, status: 'reserved', agentId: next.agentId, until: toHubMs(next.start) };
      return { id: p.id, position: p.position, status: 'free' };
    });
    const site = port.site;
    const meanOccupancy = (site.landingOccupancy + site.departureOccupancy) / 2;
    return {
      id: site.id, name: site.name, position: site.position, pads, approachFix: site.approachFix, departureFix: site.departureFix,
      holding: site.holding, landingOccupancy: site.landingOccupancy, departureOccupancy: site.departureOccupancy,
      capacity: Math.round(((site.pads.length * 3600) / meanOccupancy) * 10) / 10,
      status: port.closed ? 'closed' : 'open', queue: this.queue(port, now).slice(0, 1_000), policy: this.options.policy, active: true,
      issuedBy: this.bus.ownerId,
    };
  }

  private publish(port: Port, force: boolean): void {
    const now = this.bus.now();
    const v = this.describe(port, now);
    const key = JSON.stringify([v.pads, v.queue, v.status]);
    if (!force && key === port.lastPublished && now - port.publishedAt < (this.options.republish ?? 2)) return;
    port.lastPublished = key;
    port.publishedAt = now;
    this.bus.publishVertiport(v);
  }
}
