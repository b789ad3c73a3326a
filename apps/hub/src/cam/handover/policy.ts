import type { AdoptAgents, AgentSnapshot, OwnershipChanged } from '@cam/protocol';
import { systemClock, type Clock, type Timer } from '../../signalr/clock';
import type { HandoverPolicy, OwnerGone, OwnershipService } from '../ownership';
import { ownerOf } from '../ownership';
import type { Session } from '../session';
import { snapshotOf } from '../agent-snapshot';
import type { AgentRecord, OwnerRef, WorldStore } from '../store';
import { placeAgents, type WorkerLoad } from './placement';
import { HeldRecords, HomeRecords } from './records';

// The worker hand-over. When an owner's connection ends, its agents go to headless workers (spread by
// free capacity) with their last state and active command, under a higher epoch; a tab that comes back
// with the same ownerId takes them home again on Hello. Agents no worker has room for are held by the
// hub (unchanged, their owner gone) and adopted as soon as a worker has room. Every decision runs one at
// a time, and reads the registry afresh, so two decisions never give one agent to two owners.

export interface HandoverOptions {
  /** After an abrupt loss, how long an owner has to come back before its agents move, ms (default 3000). */
  graceMs?: number;
  /** How often held agents are offered to workers again, ms (default 1000). */
  retryMs?: number;
  /**
   * How long the hub holds an agent whose owner is gone and that no worker took, ms (CAM_HELD_TTL,
   * default 10 min); then it is removed with reason `expired`. Checked at every retry.
   */
  heldTtlMs?: number;
  /** Hub time and timers (grace periods, retries); the system clock by default. */
  clock?: Clock;
  log?: (message: string) => void;
}

/** Sends AdoptAgents to one worker connection. */
export type DeliverAdoption = (connectionId: string, adoption: AdoptAgents) => void;

export const DEFAULT_GRACE_MS = 3_000;
export const DEFAULT_HELD_TTL_MS = 10 * 60_000;

export class WorkerHandover implements HandoverPolicy {
  readonly graceMs: number;
  /** agentId -> ownerId of the owner it returns to when that owner comes back. */
  private readonly home: HomeRecords;
  /** Agents whose owner is gone and that no worker had room for, with the hub time they were first held. */
  private readonly held: HeldRecords;
  readonly heldTtlMs: number;
  /** connectionId -> grace timer of an owner lost abruptly. */
  private readonly timers = new Map<string, Timer>();
  private readonly retry: Timer;
  private chain: Promise<void> = Promise.resolve();
  private readonly clock: Clock;
  private readonly log: (message: string) => void;
  private ownership: OwnershipService | undefined;

  constructor(
    private readonly store: WorldStore,
    private readonly deliver: DeliverAdoption,
    options: HandoverOptions = {},
  ) {
    const grace = options.graceMs ?? DEFAULT_GRACE_MS;
    if (!Number.isFinite(grace) || grace < 0) throw new RangeError(`handover graceMs must be a number >= 0, got ${grace}`);
    this.graceMs = grace;
    const retryMs = options.retryMs ?? 1_000;
    if (!Number.isFinite(retryMs) || retryMs <= 0) throw new RangeError(`handover retryMs must be a number > 0, got ${retryMs}`);
    const ttl = options.heldTtlMs ?? DEFAULT_HELD_TTL_MS;
    if (!Number.isFinite(ttl) || ttl <= 0) throw new RangeError(`handover heldTtlMs (CAM_HELD_TTL) must be a number > 0, got ${ttl}`);
    this.heldTtlMs = ttl;
    this.clock = options.clock ?? systemClock;
    this.log = options.log ?? (() => {});
    // Both records are kept in the store (handover/records.ts), so any hub process can carry on.
    const failed = (error: unknown) => this.log(`handover record not stored: ${(error as Error).message}`);
    this.home = new HomeRecords(store, failed);
    this.held = new HeldRecords(store, failed);
    this.retry = this.clock.setInterval(() => {
      if (this.ownership) {
        const ownership = this.ownership;
        void this.serial(async () => {
          // Agents held by another process (or before a restart) are offered here too.
          await this.held.load();
          if (this.held.size === 0) return;
          await this.expireHeld(ownership);
          await this.placeHeld(ownership);
        });
      }
    }, retryMs);
  }

  /** Agents waiting for a worker with room. */
  heldAgents(): string[] {
    return [...this.held.keys()];
  }

  /** How many agents wait for a worker with room (the held-agents gauge). */
  heldCount(): number {
    return this.held.size;
  }

  /** The owner an adopted agent goes back to, if any. */
  homeOf(agentId: string): string | undefined {
    return this.home.get(agentId);
  }

  /** Resolves when every decision queued so far is done and its records are stored (tests, shutdown). */
  async idle(): Promise<void> {
    await this.chain;
    await Promise.all([this.home.idle(), this.held.idle()]);
  }

  dispose(): void {
    this.retry.cancel();
    for (const timer of this.timers.values()) timer.cancel();
    this.timers.clear();
  }

  async ownerGone(event: OwnerGone, ownership: OwnershipService): Promise<void> {
    this.ownership = ownership;
    const { session } = event;
    const reason: OwnershipChanged['reason'] = session.ownerKind === 'worker' ? 'worker-left' : 'owner-left';
    // A worker's successor is another worker, not itself come back: no grace. A tab lost abruptly
    // gets the grace period, unless the SignalR layer already waited that long for it.
    const wait = session.ownerKind === 'worker' || event.clean || event.closeKind === 'reconnectExpired' ? 0 : this.graceMs;
    if (wait === 0) {
      await this.serial(() => this.ownerLeft(session, reason, ownership));
      return;
    }
    this.log(`owner ${session.ownerId} lost (${event.cause ?? 'abruptly'}); its ${event.agents.length} agents move in ${wait} ms unless it comes back`);
    const timer = this.clock.setTimeout(() => {
      this.timers.delete(session.connectionId);
      void this.serial(() => this.ownerLeft(session, reason, ownership));
    }, wait);
    this.timers.set(session.connectionId, timer);
  }

  async ownerArrived(session: Session, ownership: OwnershipService): Promise<void> {
    this.ownership = ownership;
    if (session.ownerKind === 'worker') {
      await this.serial(() => this.placeHeld(ownership));
    } else if (session.ownerKind === 'tab') {
      await this.serial(() => this.reclaim(session, ownership));
    }
  }

  async released(session: Session, agents: AgentRecord[], ownership: OwnershipService): Promise<void> {
    this.ownership = ownership;
    await this.serial(async () => {
      const still = [];
      for (const record of agents) {
        const current = await this.store.getAgent(record.announcement.id);
        if (current && current.connectionId === session.connectionId) still.push(current);
      }
      await this.handOut(still, 'assigned', ownership);
    });
  }

  // ---- decisions (each runs alone)

  private serial(body: () => Promise<void>): Promise<void> {
    const run = this.chain.then(body).catch((error: unknown) => this.log(`handover failed: ${(error as Error).message}`));
    this.chain = run;
    return run;
  }

  private async ownerLeft(session: Session, reason: OwnershipChanged['reason'], ownership: OwnershipService): Promise<void> {
    // Read afresh: agents given to this connection after it ended, or reclaimed meanwhile, are counted right.
    const agents = await this.store.agentsOfConnection(session.connectionId);
    if (agents.length === 0) return;
    // A tab already back on a new connection (it said Hello while the old one was still winding down)
    // takes them itself, rather than a worker.
    if (session.ownerKind === 'tab') {
      const back = (await this.store.listSessions()).find((s) => s.ownerId === session.ownerId && s.ownerKind === 'tab' && s.connectionId !== session.connectionId);
      if (back) {
        for (const record of agents) {
          if (await ownership.transfer(record.announcement.id, ownerOf(back), 'reclaimed')) this.held.delete(record.announcement.id);
        }
        return;
      }
    }
    await this.handOut(agents, reason, ownership);
  }

  /** Gives agents to workers by free capacity; the rest are held. */
  private async handOut(
    records: readonly AgentRecord[],
    reason: OwnershipChanged['reason'],
    ownership: OwnershipService,
    since?: ReadonlyMap<string, number>,
  ): Promise<void> {
    if (records.length === 0) return;
    const workers = await this.workerLoads();
    const byId = new Map(records.map((r) => [r.announcement.id, r]));
    const { assigned, unplaced } = placeAgents([...byId.keys()], workers.map((w) => w.load));
    const now = this.clock.now();
    for (const id of unplaced) if (!this.held.has(id)) this.held.set(id, since?.get(id) ?? now);
    if (unplaced.length > 0) this.log(`no worker has room for ${unplaced.length} agents; the hub holds them`);
    for (const [connectionId, ids] of assigned) {
      const worker = workers.find((w) => w.load.connectionId === connectionId)!.ref;
      const snapshots: AgentSnapshot[] = [];
      for (const id of ids) {
        const previous = byId.get(id)!;
        // Only while the agent is where this decision found it (another process may decide too).
        const record = await ownership.transfer(id, worker, reason, { connectionId: previous.connectionId, epoch: previous.epoch });
        if (!record) continue; // removed meanwhile
        this.held.delete(id);
        if (previous.ownerKind !== 'worker') this.home.set(id, previous.ownerId);
        snapshots.push(snapshotOf(record));
      }
      if (snapshots.length > 0) this.deliver(connectionId, { agents: snapshots, reason, hubTime: this.clock.now() });
    }
  }

  /** A tab is back: its agents (on workers, held, or on its own dead connection) come home. */
  private async reclaim(session: Session, ownership: OwnershipService): Promise<void> {
    const live = new Set((await this.store.listSessions()).map((s) => s.connectionId));
    const { agents } = await this.store.contents();
    const to = ownerOf(session);
    let moved = 0;
    for (const record of agents) {
      const id = record.announcement.id;
      const home = this.home.get(id) ?? record.home ?? (record.ownerKind === 'worker' ? undefined : record.ownerId);
      if (home !== session.ownerId || record.connectionId === session.connectionId) continue;
      // Never take an agent from a live connection of the same owner (another tab of it is flying it).
      if (record.ownerKind !== 'worker' && live.has(record.connectionId)) continue;
      if (await ownership.transfer(id, to, 'reclaimed')) {
        this.home.delete(id);
        this.held.delete(id);
        moved++;
      }
    }
    if (moved > 0) {
      this.log(`${session.ownerId} reclaimed ${moved} agents`);
      await this.placeHeld(ownership);
    }
  }

  /** Offers held agents to the workers again. */
  private async placeHeld(ownership: OwnershipService): Promise<void> {
    if (this.held.size === 0) return;
    const live = new Set((await this.store.listSessions()).map((s) => s.connectionId));
    const records: AgentRecord[] = [];
    for (const id of [...this.held.keys()]) {
      const record = await this.store.getAgent(id);
      // Gone, or someone live flies it now (it was re-announced or reclaimed): no longer held.
      if (!record || live.has(record.connectionId)) this.held.delete(id);
      else records.push(record);
    }
    if (records.length === 0) return;
    // Those still unplaced are held again from the time they were first held (the TTL runs on).
    const since = new Map(this.held);
    this.held.clear();
    const workerLeft = records.filter((r) => r.ownerKind === 'worker');
    const ownerLeft = records.filter((r) => r.ownerKind !== 'worker');
    await this.handOut(workerLeft, 'worker-left', ownership, since);
    await this.handOut(ownerLeft, 'owner-left', ownership, since);
  }

  /** Removes agents held longer than heldTtlMs, with reason `expired`. */
  private async expireHeld(ownership: OwnershipService): Promise<void> {
    const now = this.clock.now();
    const expired = [...this.held].filter(([, at]) => now - at >= this.heldTtlMs).map(([id]) => id);
    if (expired.length === 0) return;
    for (const id of expired) {
      this.held.delete(id);
      this.home.delete(id);
      await ownership.remove(id, 'expired');
    }
    this.log(`${expired.length} held agents expired after ${this.heldTtlMs} ms (CAM_HELD_TTL)`);
  }

  private async workerLoads(): Promise<{ ref: OwnerRef; load: WorkerLoad }[]> {
    const out: { ref: OwnerRef; load: WorkerLoad }[] = [];
    for (const session of await this.store.listSessions()) {
      if (session.ownerKind !== 'worker' || !session.capacity) continue;
      const load = (await this.store.agentsOfConnection(session.connectionId)).length;
      out.push({ ref: ownerOf(session), load: { connectionId: session.connectionId, capacity: session.capacity, load } });
    }
    return out;
  }
}
