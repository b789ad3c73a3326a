import type {
  LeaseKind,
  LeaseResult,
  AgentAnnouncement,
  AgentState,
  Command,
  ConvoyPlan,
  NoFlyZone,
  OwnerKind,
  SarOperation,
  WorldDescription,
} from '@cam/protocol';
import { systemClock, type Clock } from '../signalr/clock';
import { ownerViolation, stateViolation } from './rules';
import type {
  AgentRecord,
  ApplyStatesResult,
  ClaimResult,
  Issuer,
  OwnerClaim,
  OwnerClaimResult,
  OwnerRecord,
  OwnerRef,
  PutResult,
  RateCell,
  RemoveResult,
  StateRate,
  StateRefusal,
  TransferExpectation,
  WorldContents,
  WorldStore,
} from './store';
import type { Session } from './session';
import { sameOwnerToken } from './owner-token';
import { LeaseTable } from './leases';

// The registry of one hub process. Promises resolve at once; each method runs without yielding,
// so a check and the change it guards cannot interleave with another caller.
//
// A stored state changes its agent's record in place (state and stateAt, together): a copy of the
// record per state was most of the hub's cost per state taken in. Every other change (owner, epoch,
// command, home) replaces the record with a new object, so a record that left the map (removed,
// transferred, re-announced) never changes again, and a changed owner or command is a new identity
// for the snapshot cache (snapshots.ts), which checks the state itself for the rest.

/** A stored record: what the store may change in place. Readers see AgentRecord (readonly). */
type LiveRecord = { -readonly [K in keyof AgentRecord]: AgentRecord[K] };

/** What the store keeps per agent: the current record, and the agent's state-rate bucket (StateRate). */
class AgentSlot implements RateCell {
  rateOf: string | undefined = undefined;
  tokens = 0;
  at = 0;

  constructor(public record: LiveRecord) {}
}

/** The refusals of a batch with none (shared: callers only read it). */
const NONE_REFUSED: readonly StateRefusal[] = Object.freeze([]);

export class MemoryWorldStore implements WorldStore {
  /** agentId -> the agent's slot: its current record and the rate cell kept beside it. */
  private readonly agents = new Map<string, AgentSlot>();
  /** connectionId -> ids of the agents it holds. */
  private readonly byConnection = new Map<string, Set<string>>();
  private readonly zones = new Map<string, NoFlyZone>();
  private readonly operations = new Map<string, SarOperation>();
  private readonly convoys = new Map<string, ConvoyPlan>();
  private readonly sessions = new Map<string, Session>();
  private readonly owners = new Map<string, OwnerRecord>();
  /** Zone and operation id -> the ownerKind of whoever published it last. */
  private readonly zoneIssuers = new Map<string, OwnerKind>();
  private readonly operationIssuers = new Map<string, OwnerKind>();
  /** Held agents (hand-over records) with the time they were first held. */
  private readonly held = new Map<string, number>();

  private readonly leases: LeaseTable;

  /** `clock` stamps each stored state (`stateAt`) and runs the lease TTLs; the system clock by default. */
  constructor(
    readonly world: WorldDescription,
    private readonly clock: Clock = systemClock,
  ) {
    this.leases = new LeaseTable(clock);
  }

  async claimAgent(announcement: AgentAnnouncement, owner: OwnerRef): Promise<ClaimResult> {
    const previous = this.agents.get(announcement.id)?.record;
    if (previous && previous.ownerId !== owner.ownerId) return { ok: false, current: previous };
    let epoch = 1;
    if (previous) epoch = previous.connectionId === owner.connectionId ? previous.epoch : previous.epoch + 1;
    const record: AgentRecord = {
      announcement: { ...announcement, ownerId: owner.ownerId, ownerKind: owner.ownerKind, epoch },
      state: announcement.state,
      stateAt: this.clock.now(),
      command: previous?.command,
      ...(previous?.home !== undefined ? { home: previous.home } : {}),
      ownerId: owner.ownerId,
      ownerKind: owner.ownerKind,
      connectionId: owner.connectionId,
      epoch,
    };
    this.put(record, previous);
    return { ok: true, record, created: !previous, previous };
  }

  async applyStates(states: readonly AgentState[], owner: OwnerRef, rate?: StateRate): Promise<ApplyStatesResult> {
    // The hot path (every state the hub takes in): one lookup per state finds the record and the rate
    // cell, the record's state is changed in place (no copy of the record), and the batch itself is
    // returned when every state is stored.
    let accepted: AgentState[] | undefined;
    let refused: StateRefusal[] | undefined;
    const stateAt = this.clock.now();
    for (let index = 0; index < states.length; index++) {
      const state = states[index];
      const slot = this.agents.get(state.id);
      if (rate !== undefined) {
        const admitted = slot !== undefined && slot.record.connectionId === owner.connectionId ? rate.takeIn(slot, state.id) : rate.take(state.id);
        if (!admitted) {
          accepted ??= states.slice(0, index);
          continue;
        }
      }
      const record = slot?.record;
      const violation = stateViolation(record, state, owner);
      if (violation) {
        accepted ??= states.slice(0, index);
        (refused ??= []).push({ index, reason: violation.reason, message: violation.detail });
        continue;
      }
      record!.state = state;
      record!.stateAt = stateAt;
      accepted?.push(state);
    }
    return { accepted: accepted ?? states, refused: refused ?? NONE_REFUSED };
  }

  async setCommand(agentId: string, command: Command): Promise<AgentRecord | undefined> {
    const slot = this.agents.get(agentId);
    if (!slot) return undefined;
    const next = { ...slot.record, command };
    slot.record = next;
    return next;
  }

  async removeAgent(agentId: string, owner: OwnerRef | null): Promise<RemoveResult> {
    const record = this.agents.get(agentId)?.record;
    if (!record) return { ok: false, reason: 'unknown-agent', message: `id: no agent '${agentId}'` };
    if (owner) {
      const violation = ownerViolation(record, owner);
      if (violation) return { ok: false, reason: violation.reason, message: violation.detail };
    }
    this.agents.delete(agentId);
    this.held.delete(agentId);
    this.unindex(record);
    return { ok: true, record };
  }

  async transferAgent(agentId: string, to: OwnerRef, expected?: TransferExpectation): Promise<AgentRecord | undefined> {
    const previous = this.agents.get(agentId)?.record;
    if (!previous) return undefined;
    if (expected && (previous.connectionId !== expected.connectionId || previous.epoch !== expected.epoch)) return undefined;
    const epoch = previous.epoch + 1;
    const record: AgentRecord = {
      ...previous,
      announcement: { ...previous.announcement, ownerId: to.ownerId, ownerKind: to.ownerKind, epoch },
      ownerId: to.ownerId,
      ownerKind: to.ownerKind,
      connectionId: to.connectionId,
      epoch,
    };
    this.put(record, previous);
    return record;
  }

  async getAgent(agentId: string): Promise<AgentRecord | undefined> {
    return this.agents.get(agentId)?.record;
  }

  async agentsOfConnection(connectionId: string): Promise<AgentRecord[]> {
    const ids = this.byConnection.get(connectionId);
    if (!ids) return [];
    return [...ids].map((id) => this.agents.get(id)!.record);
  }

  async countAgentsByOwnerKind(): Promise<Partial<Record<OwnerKind, number>>> {
    const counts: Partial<Record<OwnerKind, number>> = {};
    for (const { record } of this.agents.values()) counts[record.ownerKind] = (counts[record.ownerKind] ?? 0) + 1;
    return counts;
  }

  async putZone(zone: NoFlyZone, issuer?: Issuer): Promise<PutResult> {
    const refused = othersRecord(this.zones.get(zone.id), this.zoneIssuers.get(zone.id), issuer);
    if (refused) return refused;
    if (zone.active) {
      this.zones.set(zone.id, zone);
      if (issuer) this.zoneIssuers.set(zone.id, issuer.ownerKind);
    } else {
      this.zones.delete(zone.id);
      this.zoneIssuers.delete(zone.id);
    }
    return { ok: true };
  }

  async putOperation(operation: SarOperation, issuer?: Issuer): Promise<PutResult> {
    const current = this.operations.get(operation.id);
    // An announced operation asks a SAR service to act: any service may take it over, even one a service
    // announced (a scenario runner's scripted event, handled by the hub's embedded SAR service).
    const takeover = current?.status === 'announced' && issuer?.ownerKind === 'service';
    const refused = takeover ? undefined : othersRecord(current, this.operationIssuers.get(operation.id), issuer);
    if (refused) return refused;
    if (operation.status === 'ended') {
      this.operations.delete(operation.id);
      this.operationIssuers.delete(operation.id);
    } else {
      this.operations.set(operation.id, operation);
      if (issuer) this.operationIssuers.set(operation.id, issuer.ownerKind);
    }
    return { ok: true };
  }

  async putConvoy(plan: ConvoyPlan): Promise<void> {
    if (plan.status === 'disbanded') this.convoys.delete(plan.id);
    else this.convoys.set(plan.id, plan);
  }

  async contents(agentIds?: ReadonlySet<string>): Promise<WorldContents> {
    let agents: AgentRecord[];
    if (agentIds) {
      agents = [];
      for (const id of agentIds) {
        const slot = this.agents.get(id);
        if (slot) agents.push(slot.record);
      }
    } else {
      agents = [];
      for (const slot of this.agents.values()) agents.push(slot.record);
    }
    return {
      agents,
      zones: [...this.zones.values()],
      convoys: [...this.convoys.values()],
      operations: [...this.operations.values()],
    };
  }

  async claimOwner(claim: OwnerClaim): Promise<OwnerClaimResult> {
    const record = this.owners.get(claim.ownerId);
    if (!record) {
      const created: OwnerRecord = { ownerId: claim.ownerId, token: claim.fresh, ...(claim.sub !== undefined ? { sub: claim.sub } : {}) };
      this.owners.set(claim.ownerId, created);
      return { ok: true, token: created.token, created: true };
    }
    if (record.sub !== undefined && claim.sub !== undefined && record.sub !== claim.sub) return { ok: false, why: 'subject', boundTo: record.sub };
    // The bound subject itself proves the id (a restarted program with the same credentials).
    if (record.sub !== undefined && claim.sub === record.sub) return { ok: true, token: record.token, created: false };
    if (!sameOwnerToken(record.token, claim.presented)) return { ok: false, why: 'token' };
    return { ok: true, token: record.token, created: false };
  }

  async getOwner(ownerId: string): Promise<OwnerRecord | undefined> {
    return this.owners.get(ownerId);
  }

  async setHome(agentId: string, ownerId: string | undefined): Promise<void> {
    const slot = this.agents.get(agentId);
    if (!slot) return;
    const { home: _old, ...rest } = slot.record;
    slot.record = ownerId === undefined ? rest : { ...rest, home: ownerId };
  }

  async heldAgents(): Promise<Map<string, number>> {
    return new Map(this.held);
  }

  async holdAgents(since: ReadonlyMap<string, number>): Promise<void> {
    for (const [id, at] of since) if (!this.held.has(id)) this.held.set(id, at);
  }

  async unholdAgents(agentIds: readonly string[]): Promise<void> {
    for (const id of agentIds) this.held.delete(id);
  }

  async acquireLease(kind: LeaseKind, id: string, holder: string, ttlMs: number): Promise<LeaseResult> {
    return this.leases.acquire(kind, id, holder, ttlMs);
  }

  async releaseLease(kind: LeaseKind, id: string, holder: string): Promise<boolean> {
    return this.leases.release(kind, id, holder);
  }

  async putSession(session: Session): Promise<void> {
    this.sessions.set(session.connectionId, session);
  }

  async deleteSession(connectionId: string): Promise<void> {
    this.sessions.delete(connectionId);
  }

  async listSessions(): Promise<Session[]> {
    return [...this.sessions.values()];
  }

  private put(record: LiveRecord, previous: AgentRecord | undefined): void {
    if (previous && previous.connectionId !== record.connectionId) this.unindex(previous);
    const slot = this.agents.get(record.announcement.id);
    if (slot) slot.record = record;
    else this.agents.set(record.announcement.id, new AgentSlot(record));
    let ids = this.byConnection.get(record.connectionId);
    if (!ids) this.byConnection.set(record.connectionId, (ids = new Set()));
    ids.add(record.announcement.id);
  }

  private unindex(record: AgentRecord): void {
    const ids = this.byConnection.get(record.connectionId);
    if (!ids) return;
    ids.delete(record.announcement.id);
    if (ids.size === 0) this.byConnection.delete(record.connectionId);
  }
}

/** A refusal when `current` was issued by another owner and the issuer may not take it over (see Issuer). */
function othersRecord(current: { issuedBy?: string } | undefined, currentKind: OwnerKind | undefined, issuer: Issuer | undefined): PutResult | undefined {
  if (!issuer || !current || issuer.override) return undefined;
  if (current.issuedBy === undefined || current.issuedBy === issuer.ownerId) return undefined;
  if (issuer.ownerKind === 'service' && currentKind !== 'service') return undefined;
  return { ok: false, issuedBy: current.issuedBy };
}
