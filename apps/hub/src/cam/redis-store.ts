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
  RemoveResult,
  StateRate,
  StateRefusal,
  TransferExpectation,
  WorldContents,
  WorldStore,
} from './store';
import type { Session } from './session';
import { sameOwnerToken } from './owner-token';
import { keysFor, type Keys } from './redis/keys';
import { fieldsOf, recordOf } from './redis/record';
import { ScriptRunner, type RedisCommands, type Reply } from './redis/runner';
import { OwnerCache, type OwnerFields } from './redis-owner-cache';
import {
  ACQUIRE_LEASE,
  KINDS_OF,
  PROBE_OWNERS,
  RELEASE_LEASE,
  CLAIM_AGENT,
  CLAIM_OWNER,
  OWNERS_OF,
  PUT_ISSUED,
  REMOVE_AGENT,
  SET_COMMAND,
  SET_HOME,
  TRANSFER_AGENT,
  WRITE_STATES,
} from './redis/scripts';

// The registry in Redis, shared by every hub process of one world. Each check-and-change is one Lua
// script (redis/scripts.ts), so it is atomic across processes. States are the hot path: a batch is
// checked against this process's cache of owner fields (redis-owner-cache.ts, kept by the changes the
// scripts publish), or, when the cache cannot answer, in one script call that also fills it; the
// accepted states are kept here, newest per agent, and written every `stateWriteMs` in one script
// call per process (guarded by the connection and epoch they were accepted under). Reads of this
// process see its unwritten states.

export interface RedisStoreOptions {
  /** Key prefix (default `cam:`): several worlds may share one server. */
  prefix?: string;
  /** This hub process (sessions name it; sendTo routes by it). */
  processId: string;
  /** Stamps stateAt; the system clock by default. */
  clock?: Clock;
  /**
   * How often the newest accepted state of each agent is written, ms (default 250). Every agent is
   * written at most this often, whatever its rate: at 10 Hz that is 1 write in 2.5 states, and a
   * restart resumes each agent from a state at most this old (plus what the AOF fsync policy loses).
   */
  stateWriteMs?: number;
  /** How long a process counts as alive after its last heartbeat, ms (default 5000; renewed every third). */
  processTtlMs?: number;
  /**
   * The owner cache's bound, ms (default 500): states are checked against it only while a probe sent
   * less than this long ago came back through the owners channel, so a change of owner goes unseen
   * for at most this long. `startOwnerCache()` turns the cache on (once the channel is subscribed).
   */
  ownerCacheMaxAgeMs?: number;
  /** How often the owners channel is probed, ms (default 100). */
  ownerProbeMs?: number;
}

interface PendingState {
  readonly connectionId: string;
  readonly epoch: number;
  readonly state: AgentState;
  readonly stateAt: number;
}

/** A session as stored: which process holds its connection. */
export interface StoredSession extends Session {
  readonly process: string;
}

export const DEFAULT_STATE_WRITE_MS = 250;
export const DEFAULT_PROCESS_TTL_MS = 5_000;
/** Agents per KINDS_OF call (/metrics). */
const KINDS_PER_CALL = 1_000;

export class RedisWorldStore implements WorldStore {
  readonly keys: Keys;
  readonly processId: string;
  readonly stateWriteMs: number;
  readonly processTtlMs: number;
  private readonly scripts: ScriptRunner;
  private readonly clock: Clock;
  /** Owner fields of agents, kept by the changes published on the owners channel. */
  readonly owners: OwnerCache;
  private pending = new Map<string, PendingState>();
  private writing: Promise<void> = Promise.resolve();
  private readonly writer: ReturnType<typeof setInterval>;
  private readonly heartbeat: ReturnType<typeof setInterval>;
  private closed = false;
  /** Connections of this process that said Hello (sendTo delivers to them here). */
  private readonly localSessions = new Set<string>();
  /** States written, and write calls that failed (Redis away): the metrics read them. */
  statesWritten = 0;
  stateWriteFailures = 0;
  /** State batches whose owner fields were read from Redis (the owner cache could not answer). */
  ownerReads = 0;
  /** States dropped because their owners could not be read (Redis away): neither stored nor fanned out. */
  statesDroppedUnreachable = 0;

  constructor(
    readonly world: WorldDescription,
    private readonly redis: RedisCommands,
    options: RedisStoreOptions,
  ) {
    this.keys = keysFor(options.prefix);
    this.processId = options.processId;
    this.clock = options.clock ?? systemClock;
    this.stateWriteMs = options.stateWriteMs ?? DEFAULT_STATE_WRITE_MS;
    if (!Number.isFinite(this.stateWriteMs) || this.stateWriteMs <= 0) throw new RangeError(`stateWriteMs must be a number > 0, got ${this.stateWriteMs}`);
    this.processTtlMs = options.processTtlMs ?? DEFAULT_PROCESS_TTL_MS;
    this.scripts = new ScriptRunner(redis);
    this.owners = new OwnerCache(this.processId, {
      probe: (token) => this.scripts.run(PROBE_OWNERS, [this.keys.prefix, token]),
      // Real time, whatever the hub's clock: the bound is about pub/sub deliveries.
      now: () => performance.now(),
      ...(options.ownerProbeMs !== undefined ? { probeMs: options.ownerProbeMs } : {}),
      ...(options.ownerCacheMaxAgeMs !== undefined ? { maxAgeMs: options.ownerCacheMaxAgeMs } : {}),
    });
    this.writer = setInterval(() => void this.flushStates().catch(() => {}), this.stateWriteMs);
    this.writer.unref();
    this.heartbeat = setInterval(() => void this.beat().catch(() => {}), Math.max(1, Math.floor(this.processTtlMs / 3)));
    this.heartbeat.unref();
  }

  /** Marks this process alive (sessions of processes without a heartbeat are not listed). */
  async beat(): Promise<void> {
    await this.redis.sendCommand(['SET', this.keys.process(this.processId), String(this.clock.now()), 'PX', String(this.processTtlMs)]);
  }

  /** Writes the unwritten states now (one script call), and waits for a write under way. */
  flushStates(): Promise<void> {
    const run = this.writing.then(async () => {
      if (this.pending.size === 0) return;
      const batch = this.pending;
      this.pending = new Map();
      const args: (string | number)[] = [this.keys.prefix];
      for (const [id, p] of batch) args.push(id, p.connectionId, p.epoch, JSON.stringify(p.state), p.stateAt);
      try {
        this.statesWritten += Number(await this.scripts.run(WRITE_STATES, args));
      } catch (error) {
        this.stateWriteFailures++;
        // Kept for the next write, unless a newer state of the agent arrived meanwhile.
        for (const [id, p] of batch) if (!this.pending.has(id)) this.pending.set(id, p);
        throw error;
      }
    });
    this.writing = run.catch(() => {});
    return run;
  }

  /** Turns the owner cache on: call once `keys.ownersChannel` is subscribed, with `owners.receive` as its handler. */
  startOwnerCache(): void {
    this.owners.start();
  }

  /** Stops the timers and writes what is left. */
  async close(): Promise<void> {
    if (this.closed) return;
    this.closed = true;
    clearInterval(this.writer);
    clearInterval(this.heartbeat);
    this.owners.stop();
    await this.flushStates().catch(() => {});
  }

  async claimAgent(announcement: AgentAnnouncement, owner: OwnerRef): Promise<ClaimResult> {
    const stateAt = this.clock.now();
    const reply = (await this.scripts.run(CLAIM_AGENT, [
      this.keys.prefix,
      announcement.id,
      owner.ownerId,
      owner.ownerKind,
      owner.connectionId,
      JSON.stringify(announcement),
      JSON.stringify(announcement.state),
      stateAt,
    ])) as Reply[];
    const previous = this.withPending(recordOf(reply[1]));
    if (reply[0] === 0) return { ok: false, current: previous! };
    // The announced state replaces an unwritten older one.
    this.pending.delete(announcement.id);
    const epoch = Number(reply[2]);
    const change = Number(reply[3]);
    if (change > 0) this.owners.changed(announcement.id, { ownerId: owner.ownerId, connectionId: owner.connectionId, epoch }, change);
    const record: AgentRecord = {
      announcement: { ...announcement, ownerId: owner.ownerId, ownerKind: owner.ownerKind, epoch },
      state: announcement.state,
      stateAt,
      ...(previous?.command !== undefined ? { command: previous.command } : {}),
      ownerId: owner.ownerId,
      ownerKind: owner.ownerKind,
      connectionId: owner.connectionId,
      epoch,
    };
    return { ok: true, record, created: !previous, previous };
  }

  async applyStates(states: readonly AgentState[], owner: OwnerRef, rate?: StateRate): Promise<ApplyStatesResult> {
    if (states.length === 0) return { accepted: [], refused: [] };
    const ids = states.map((state) => state.id);
    let owners: readonly (OwnerFields | undefined)[] | undefined = this.owners.lookup(ids);
    if (!owners) {
      try {
        owners = await this.readOwners(ids);
      } catch (error) {
        this.statesDroppedUnreachable += states.length;
        throw error;
      }
    }
    const stateAt = this.clock.now();
    const accepted: AgentState[] = [];
    let refused: StateRefusal[] | undefined;
    for (let index = 0; index < states.length; index++) {
      const state = states[index];
      // No cell kept beside the agent here: every id by the connection's own table.
      if (rate !== undefined && !rate.take(state.id)) continue;
      const fields = owners[index];
      const violation = stateViolation(fields ? ownerFields(state.id, fields) : undefined, state, owner);
      if (violation) {
        (refused ??= []).push({ index, reason: violation.reason, message: violation.detail });
        continue;
      }
      this.pending.set(state.id, { connectionId: fields!.connectionId, epoch: fields!.epoch, state, stateAt });
      accepted.push(state);
    }
    return { accepted, refused: refused ?? [] };
  }

  /** The owner fields of some agents from Redis (one script call), filling the owner cache. */
  private async readOwners(ids: readonly string[]): Promise<(OwnerFields | undefined)[]> {
    this.ownerReads++;
    const reply = (await this.scripts.run(OWNERS_OF, [this.keys.prefix, ...ids])) as string[];
    const out: (OwnerFields | undefined)[] = new Array(ids.length);
    for (let i = 0; i < ids.length; i++) {
      const ownerId = reply[1 + 3 * i];
      out[i] = ownerId === '' ? undefined : { ownerId, connectionId: reply[2 + 3 * i], epoch: Number(reply[3 + 3 * i]) };
    }
    this.owners.fill(Number(reply[0]), ids, out);
    return out;
  }

  async setCommand(agentId: string, command: Command): Promise<AgentRecord | undefined> {
    const reply = await this.scripts.run(SET_COMMAND, [this.keys.prefix, agentId, JSON.stringify(command)]);
    return this.withPending(recordOf(reply ?? undefined));
  }

  async removeAgent(agentId: string, owner: OwnerRef | null): Promise<RemoveResult> {
    const reply = (await this.scripts.run(REMOVE_AGENT, [this.keys.prefix, agentId, owner?.ownerId ?? '', owner?.connectionId ?? ''])) as Reply[];
    if (reply[0] === 0) return { ok: false, reason: 'unknown-agent', message: `id: no agent '${agentId}'` };
    const record = this.withPending(recordOf(reply[1]))!;
    if (reply[0] === 2) {
      const violation = ownerViolation(record, owner!)!;
      return { ok: false, reason: violation.reason, message: violation.detail };
    }
    this.pending.delete(agentId);
    this.owners.changed(agentId, undefined, Number(reply[2]));
    return { ok: true, record };
  }

  async transferAgent(agentId: string, to: OwnerRef, expected?: TransferExpectation): Promise<AgentRecord | undefined> {
    // The new owner starts from the newest state this process has: write it first.
    if (this.pending.has(agentId)) await this.flushStates().catch(() => {});
    const reply = (await this.scripts.run(TRANSFER_AGENT, [
      this.keys.prefix,
      agentId,
      to.ownerId,
      to.ownerKind,
      to.connectionId,
      expected?.connectionId ?? '',
      expected ? String(expected.epoch) : '',
    ])) as Reply[];
    if (reply[0] !== 1) return undefined;
    const previous = this.withPending(recordOf(reply[1]))!;
    this.pending.delete(agentId);
    const epoch = Number(reply[2]);
    this.owners.changed(agentId, { ownerId: to.ownerId, connectionId: to.connectionId, epoch }, Number(reply[3]));
    return {
      ...previous,
      announcement: { ...previous.announcement, ownerId: to.ownerId, ownerKind: to.ownerKind, epoch },
      ownerId: to.ownerId,
      ownerKind: to.ownerKind,
      connectionId: to.connectionId,
      epoch,
    };
  }

  async getAgent(agentId: string): Promise<AgentRecord | undefined> {
    const reply = (await this.redis.sendCommand(['HGETALL', this.keys.agent(agentId)])) as Reply;
    return this.withPending(recordOf(reply));
  }

  async agentsOfConnection(connectionId: string): Promise<AgentRecord[]> {
    const ids = (await this.redis.sendCommand(['SMEMBERS', this.keys.conn(connectionId)])) as string[];
    const records = await this.records(ids);
    // The index is changed in the same scripts as the records; the filter is belt and braces.
    return records.filter((r) => r.connectionId === connectionId);
  }

  async countAgentsByOwnerKind(): Promise<Partial<Record<OwnerKind, number>>> {
    const ids = (await this.redis.sendCommand(['SMEMBERS', this.keys.agents])) as string[];
    // One script call per 1,000 agents (not one HGET each), so a scrape stays a few calls.
    const chunks: Promise<Reply>[] = [];
    for (let start = 0; start < ids.length; start += KINDS_PER_CALL) chunks.push(this.scripts.run(KINDS_OF, [this.keys.prefix, ...ids.slice(start, start + KINDS_PER_CALL)]));
    const counts: Partial<Record<OwnerKind, number>> = {};
    for (const kinds of await Promise.all(chunks)) for (const kind of kinds as string[]) if (kind) counts[kind as OwnerKind] = (counts[kind as OwnerKind] ?? 0) + 1;
    return counts;
  }

  async putZone(zone: NoFlyZone, issuer?: Issuer): Promise<PutResult> {
    const k = this.keys;
    return this.putIssued(k.zones, k.zoneIssuedBy, k.zoneIssuerKind, zone.id, zone.active ? JSON.stringify(zone) : '', zone.issuedBy, issuer);
  }

  async putOperation(operation: SarOperation, issuer?: Issuer): Promise<PutResult> {
    const k = this.keys;
    const json = operation.status === 'ended' ? '' : JSON.stringify(operation);
    return this.putIssued(k.operations, k.operationIssuedBy, k.operationIssuerKind, operation.id, json, operation.issuedBy, issuer, true);
  }

  async putConvoy(plan: ConvoyPlan): Promise<void> {
    if (plan.status === 'disbanded') await this.redis.sendCommand(['HDEL', this.keys.convoys, plan.id]);
    else await this.redis.sendCommand(['HSET', this.keys.convoys, plan.id, JSON.stringify(plan)]);
  }

  async contents(agentIds?: ReadonlySet<string>): Promise<WorldContents> {
    const ids = agentIds ? [...agentIds] : ((await this.redis.sendCommand(['SMEMBERS', this.keys.agents])) as string[]);
    const [agents, zones, convoys, operations] = await Promise.all([
      this.records(ids),
      this.values<NoFlyZone>(this.keys.zones),
      this.values<ConvoyPlan>(this.keys.convoys),
      this.values<SarOperation>(this.keys.operations),
    ]);
    return { agents, zones, convoys, operations };
  }

  async claimOwner(claim: OwnerClaim): Promise<OwnerClaimResult> {
    const fresh: OwnerRecord = { ownerId: claim.ownerId, token: claim.fresh, ...(claim.sub !== undefined ? { sub: claim.sub } : {}) };
    const reply = (await this.scripts.run(CLAIM_OWNER, [this.keys.owners, claim.ownerId, JSON.stringify(fresh)])) as Reply[];
    const record = JSON.parse(String(reply[1])) as OwnerRecord;
    if (reply[0] === 1) return { ok: true, token: record.token, created: true };
    // The same rule as the memory store; the token is compared here, in constant time.
    if (record.sub !== undefined && claim.sub !== undefined && record.sub !== claim.sub) return { ok: false, why: 'subject', boundTo: record.sub };
    if (record.sub !== undefined && claim.sub === record.sub) return { ok: true, token: record.token, created: false };
    if (!sameOwnerToken(record.token, claim.presented)) return { ok: false, why: 'token' };
    return { ok: true, token: record.token, created: false };
  }

  async getOwner(ownerId: string): Promise<OwnerRecord | undefined> {
    const json = (await this.redis.sendCommand(['HGET', this.keys.owners, ownerId])) as string | null;
    return json ? (JSON.parse(json) as OwnerRecord) : undefined;
  }

  async setHome(agentId: string, ownerId: string | undefined): Promise<void> {
    await this.scripts.run(SET_HOME, [this.keys.prefix, agentId, ownerId ?? '']);
  }

  async heldAgents(): Promise<Map<string, number>> {
    const reply = (await this.redis.sendCommand(['HGETALL', this.keys.held])) as Record<string, string> | string[];
    const held = new Map<string, number>();
    for (const [id, at] of fieldsOf(reply)) held.set(id, Number(at));
    return held;
  }

  async holdAgents(since: ReadonlyMap<string, number>): Promise<void> {
    await Promise.all([...since].map(([id, at]) => this.redis.sendCommand(['HSETNX', this.keys.held, id, String(at)])));
  }

  async unholdAgents(agentIds: readonly string[]): Promise<void> {
    if (agentIds.length > 0) await this.redis.sendCommand(['HDEL', this.keys.held, ...agentIds]);
  }

  async acquireLease(kind: LeaseKind, id: string, holder: string, ttlMs: number): Promise<LeaseResult> {
    const reply = (await this.scripts.run(ACQUIRE_LEASE, [this.keys.lease(kind, id), holder, ttlMs])) as Reply[];
    return { held: reply[0] === 1, holder: String(reply[1]), ttlMs: Math.max(0, Number(reply[2])) };
  }

  async releaseLease(kind: LeaseKind, id: string, holder: string): Promise<boolean> {
    return (await this.scripts.run(RELEASE_LEASE, [this.keys.lease(kind, id), holder])) === 1;
  }

  async putSession(session: Session): Promise<void> {
    this.localSessions.add(session.connectionId);
    const stored: StoredSession = { ...session, process: this.processId };
    await this.redis.sendCommand(['HSET', this.keys.sessions, session.connectionId, JSON.stringify(stored)]);
  }

  async deleteSession(connectionId: string): Promise<void> {
    this.localSessions.delete(connectionId);
    await this.redis.sendCommand(['HDEL', this.keys.sessions, connectionId]);
  }

  /** Sessions of live processes (a process that died without a goodbye stops being listed within processTtlMs). */
  async listSessions(): Promise<StoredSession[]> {
    const sessions = await this.allSessions();
    const alive = await this.liveProcesses(sessions.map((s) => s.process));
    return sessions.filter((s) => alive.has(s.process));
  }

  /** Every stored session, of live and dead processes. */
  async allSessions(): Promise<StoredSession[]> {
    const values = (await this.redis.sendCommand(['HVALS', this.keys.sessions])) as string[];
    return values.map((v) => JSON.parse(v) as StoredSession);
  }

  /** Whether the connection's session was put by this process. */
  isLocalSession(connectionId: string): boolean {
    return this.localSessions.has(connectionId);
  }

  /** The process holding a connection, if the connection has a session. */
  async processOf(connectionId: string): Promise<string | undefined> {
    const json = (await this.redis.sendCommand(['HGET', this.keys.sessions, connectionId])) as string | null;
    return json ? (JSON.parse(json) as StoredSession).process : undefined;
  }

  /** Which of these processes have a heartbeat. */
  async liveProcesses(processIds: readonly string[]): Promise<Set<string>> {
    const unique = [...new Set(processIds)];
    if (unique.length === 0) return new Set();
    const found = (await this.redis.sendCommand(['MGET', ...unique.map((p) => this.keys.process(p))])) as (string | null)[];
    return new Set(unique.filter((_, i) => found[i] !== null || unique[i] === this.processId));
  }

  // ---- helpers

  private async putIssued(data: string, by: string, kinds: string, id: string, json: string, issuedBy: string | undefined, issuer: Issuer | undefined, operation = false): Promise<PutResult> {
    const reply = (await this.scripts.run(PUT_ISSUED, [
      data,
      by,
      kinds,
      id,
      json,
      issuer ? '1' : '0',
      issuer?.ownerId ?? '',
      issuer?.ownerKind ?? '',
      issuer?.override ? '1' : '0',
      issuedBy ?? '',
      operation ? '1' : '0',
    ])) as Reply[];
    return reply[0] === 1 ? { ok: true } : { ok: false, issuedBy: String(reply[1]) };
  }

  private async records(ids: readonly string[]): Promise<AgentRecord[]> {
    // One command per agent, sent together (pipelined by the client).
    const replies = await Promise.all(ids.map((id) => this.redis.sendCommand(['HGETALL', this.keys.agent(id)]) as Promise<Reply>));
    const out: AgentRecord[] = [];
    for (const reply of replies) {
      const record = this.withPending(recordOf(reply));
      if (record) out.push(record);
    }
    return out;
  }

  private async values<T>(key: string): Promise<T[]> {
    const values = (await this.redis.sendCommand(['HVALS', key])) as string[];
    return values.map((v) => JSON.parse(v) as T);
  }

  /** The record with this process's unwritten state, when it was accepted under the record's owner. */
  private withPending(record: AgentRecord | undefined): AgentRecord | undefined {
    if (!record) return undefined;
    const p = this.pending.get(record.announcement.id);
    if (!p || p.connectionId !== record.connectionId || p.epoch !== record.epoch) return record;
    return { ...record, state: p.state, stateAt: p.stateAt };
  }
}

/** Just the owner fields of a record: what the state rules read. */
function ownerFields(id: string, f: OwnerFields): AgentRecord {
  return { announcement: { id } as AgentAnnouncement, state: undefined as unknown as AgentState, ownerId: f.ownerId, ownerKind: 'tab', connectionId: f.connectionId, epoch: f.epoch };
}
