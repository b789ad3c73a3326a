import type { GeoArea, NoFlyZone, SarOperation, Vec3 } from '@cam/protocol';
import { shapeBounds, type Shape } from '../geometry/obstacles';
import { planCoverage, type CoveragePlan } from '../sar/coverage';
import { CoverageGrid } from '../sar/grid';
import type { ServiceBus } from './bus';
import { areaToShape } from './zones';

// The search-and-rescue service: takes an announced operation, closes the airspace around it for other
// traffic (a NoFlyZone with the operation's id), tasks quadrotors with search patterns over the area,
// tracks coverage from their states, and ends the operation when the area is covered or the window closes.

export interface SarServiceOptions {
  swath: number;
  overlap: number;
  altitude: number;
  altitudeStep: number;
  speed: number;
  /** Existing quadrotors the service may task, in order of preference. */
  units: string[];
  /** Else spawn this many units at base (needs a bus that can spawn). */
  spawn?: { count: number; base?: Vec3 };
  zoneMargin: number;
  floor: number;
  ceiling: number;
  /** Seconds between coverage reports. */
  reportEvery: number;
  /** End when this fraction is covered (default 1: every cell), else when every track is flown or the window ends. */
  coverageTarget?: number;
}

/** What the service did for one operation, for the report. */
export interface OperationRecord {
  id: string;
  units: string[];
  pattern: CoveragePlan['pattern'];
  spacing: number;
  trackLengths: number[];
  activatedAt: number;
  endedAt?: number;
  endReason?: 'covered' | 'tracks-flown' | 'window' | 'operator';
  coverage: number;
}

interface Running {
  op: SarOperation;
  shape: Shape;
  grid: CoverageGrid;
  record: OperationRecord;
  /** Last waypoint of each unit's search track: when all are reached the pattern is flown. */
  ends: Vec3[];
  finished: boolean[];
  lastReport: number;
  endAt: number;
}

export class SarService {
  private readonly running = new Map<string, Running>();
  private readonly busy = new Set<string>();
  /** Units this service spawned: idle ones are tasked again before any new one is spawned. */
  private readonly pool: string[] = [];
  readonly operations: OperationRecord[] = [];
  /** Operations this service would run but whose lease another instance holds (latest version seen). */
  private readonly waiting = new Map<string, SarOperation>();

  constructor(private readonly bus: ServiceBus, private readonly options: SarServiceOptions) {}

  /** Units exempt from each zone this service closed: zone id -> agent ids. */
  exemptions(): Map<string, string[]> {
    return new Map(this.operations.map((o) => [o.id, o.units]));
  }

  /** A SarOperation arrived on the topic (from an operator, the web app, or this service's own echo). */
  onOperation(op: SarOperation): void {
    const mine = this.running.get(op.id);
    const leases = this.bus.leases;
    if (op.status === 'ended') {
      this.waiting.delete(op.id);
      if (mine && op.issuedBy !== this.bus.ownerId) this.end(mine, 'operator');
      else if (!mine) leases?.drop('sar', op.id);
      return;
    }
    if (mine || this.operations.some((o) => o.id === op.id)) return;
    if (leases) {
      // Another instance may run it: only the lease holder does. Still wanted here, so this service
      // takes it over if the holder stops renewing (leaseGained); run by another, it is 'active' by now.
      // An active one is wanted only when this owner ran it before (a restart: the lease is still its own).
      if (op.status !== 'announced' && !this.waiting.has(op.id) && op.issuedBy !== this.bus.ownerId) return;
      this.waiting.set(op.id, op);
      leases.want('sar', op.id);
      if (leases.holds('sar', op.id)) this.leaseGained(op.id);
      return;
    }
    if (op.status === 'announced') this.activate(op);
  }

  /** This instance now holds the lease of an operation it waits for: it runs it. */
  leaseGained(id: string): void {
    const op = this.waiting.get(id);
    if (!op || this.running.has(id)) return;
    this.waiting.delete(id);
    this.activate(op);
  }

  private activate(announced: SarOperation): void {
    const now = this.bus.now();
    const shape = areaToShape(announced.area, this.bus.origin);
    const units = this.takeUnits(announced.id, shape, announced.units ?? []);
    if (units.length === 0) {
      this.bus.warn(`SAR operation ${announced.id}: no units available; operation not started`);
      return;
    }
    const plan = planCoverage(shape, { swath: this.options.swath, units: units.length, overlap: this.options.overlap });
    const startMs = announced.start ?? now * 1000;
    const endMs = announced.end ?? startMs + 15 * 60_000;
    const op: SarOperation = {
      ...announced,
      status: 'active',
      start: Math.round(startMs),
      end: Math.round(endMs),
      units,
      coverage: 0,
      issuedBy: this.bus.ownerId,
    };
    const record: OperationRecord = {
      id: op.id,
      units,
      pattern: plan.pattern,
      spacing: plan.spacing,
      trackLengths: plan.lengths,
      activatedAt: now,
      coverage: 0,
    };
    const ends: Vec3[] = [];
    units.forEach((agentId, u) => {
      const z = this.options.altitude + u * this.options.altitudeStep;
      const waypoints: Vec3[] = plan.tracks[u].map((p) => [p[0], p[1], z]);
      ends.push(waypoints[waypoints.length - 1]);
      this.bus.sendCommand({
        agentId,
        command: { kind: 'waypoints', waypoints, speed: this.options.speed, tolerance: Math.max(2, this.options.swath / 8) },
        issuedBy: this.bus.ownerId,
        commandId: `${op.id}:search:${u}`,
      });
    });
    const running: Running = {
      op,
      shape,
      grid: new CoverageGrid(shape, Math.max(1, this.options.swath / 8)),
      record,
      ends,
      finished: units.map(() => false),
      lastReport: now,
      endAt: endMs / 1000,
    };
    this.running.set(op.id, running);
    this.operations.push(record);
    this.bus.publishSarOperation(op);
    this.bus.publishNoFlyZone(this.zoneFor(op, true));
  }

  private takeUnits(opId: string, shape: Shape, requested: readonly string[]): string[] {
    // Quadrotors the operator named in the announcement come first, when known and not busy elsewhere.
    const asked = requested.filter((id) => !this.busy.has(id) && this.bus.state(id));
    if (asked.length > 0) {
      asked.forEach((id) => this.busy.add(id));
      return asked;
    }
    const free = [...this.options.units, ...this.pool].filter((id) => !this.busy.has(id) && this.bus.state(id));
    if (free.length > 0) {
      free.forEach((id) => this.busy.add(id));
      return free;
    }
    const spawn = this.options.spawn;
    if (!spawn || !this.bus.spawnUnits) return [];
    const ids = Array.from({ length: spawn.count }, (_, k) => `${opId}-unit-${k + 1}`);
    this.bus.spawnUnits(ids, spawn.base ?? this.defaultBase(shape));
    this.pool.push(...ids);
    ids.forEach((id) => this.busy.add(id));
    return ids;
  }

  /** Where spawned units start without a configured base: just south of the area, low. */
  private defaultBase(shape: Shape): Vec3 {
    const [x0, y0, x1] = shapeBounds(shape);
    return [(x0 + x1) / 2, y0 - 50, 30];
  }

  private zoneFor(op: SarOperation, active: boolean): NoFlyZone {
    const m = this.options.zoneMargin;
    const area: GeoArea = op.area.kind === 'circle' && m > 0 ? { ...op.area, radius: op.area.radius + m } : op.area;
    return {
      id: op.id,
      area,
      floor: this.options.floor,
      ceiling: this.options.ceiling,
      active,
      reason: `SAR operation ${op.id}; exempt: ${(op.units ?? []).join(' ')}`,
      issuedBy: this.bus.ownerId,
    };
  }

  /** Periodic: marks coverage from the units' states, reports progress, ends finished operations. */
  tick(): void {
    const now = this.bus.now();
    const radius = this.options.swath / 2;
    const target = this.options.coverageTarget ?? 1;
    for (const run of this.running.values()) {
      const units = run.op.units ?? [];
      units.forEach((id, u) => {
        const s = this.bus.state(id);
        if (!s) return;
        run.grid.mark(s.position[0], s.position[1], radius);
        const end = run.ends[u];
        if (Math.hypot(s.position[0] - end[0], s.position[1] - end[1]) <= Math.max(3, this.options.swath / 4)) run.finished[u] = true;
      });
      run.record.coverage = run.grid.fraction();
      if (run.record.coverage >= target) this.end(run, 'covered');
      else if (run.finished.every(Boolean)) this.end(run, 'tracks-flown');
      else if (now >= run.endAt) this.end(run, 'window');
      else if (now - run.lastReport >= this.options.reportEvery) {
        run.lastReport = now;
        run.op = { ...run.op, coverage: round4(run.record.coverage) };
        this.bus.publishSarOperation(run.op);
      }
    }
  }

  private end(run: Running, reason: NonNullable<OperationRecord['endReason']>): void {
    this.running.delete(run.op.id);
    this.bus.leases?.drop('sar', run.op.id);
    run.record.endedAt = this.bus.now();
    run.record.endReason = reason;
    run.record.coverage = run.grid.fraction();
    const op: SarOperation = { ...run.op, status: 'ended', coverage: round4(run.record.coverage), issuedBy: this.bus.ownerId };
    this.bus.publishSarOperation(op);
    this.bus.publishNoFlyZone(this.zoneFor(run.op, false));
    // Units hold where they are, ready for the next tasking.
    for (const agentId of run.op.units ?? []) {
      this.busy.delete(agentId);
      this.bus.sendCommand({ agentId, command: { kind: 'hold' }, issuedBy: this.bus.ownerId, commandId: `${op.id}:done` });
    }
  }
}

const round4 = (x: number): number => Math.round(x * 1e4) / 1e4;
