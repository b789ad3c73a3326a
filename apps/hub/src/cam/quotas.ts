import type { AgentState, NoFlyZone, OwnerKind, SarOperation, Subscription } from '@cam/protocol';
import { principalFromUser } from '../auth/principal';
import type { Clock } from '../signalr/clock';
import type { HubCallerContext } from '../signalr/types';
import { CamError } from './errors';
import type { Session } from './session';
import type { RateCell, StateRate, WorldStore } from './store';

// How much of the hub one owner, principal or connection may use. Every limit has a default, an
// environment variable (quotaLimitsFromEnv) and a name that its refusal carries, so a client that hits
// one learns which and how to raise it; every refusal is counted by limit in /metrics.

export interface QuotaLimits {
  /** Live agents per owner for tabs, bridges, replays and external programs. */
  agentsPerOwner: number;
  /** Live agents per owner for services and workers (they fly many on behalf of others). */
  agentsPerServiceOwner: number;
  /** Active no-fly zones one principal has published. */
  zonesPerPrincipal: number;
  /** Open SAR operations one principal has published. */
  operationsPerPrincipal: number;
  /** Open connections of one principal (anonymous principals: per remote address). */
  connectionsPerPrincipal: number;
  /** Distinct agent ids one connection has subscribed to, summed over its Subscribe calls. */
  subscribedAgentsPerConnection: number;
  /** Commands per second per connection (a token bucket holding one second's worth). */
  commandsPerSecond: number;
  /**
   * States per agent per second (bursts of twice that); the excess is refused (StatesRefused reason
   * `quota`), never coalesced: the publisher learns it, and no sim needs more than 1 kHz per agent.
   */
  statesPerAgentPerSecond: number;
  /**
   * Relayed messages (conflict advisories, vertiports, vertiport slots and slot requests) per second
   * per connection, bursts of twice that: each is sent on to every subscriber, so a flood would fill
   * their queues (and close the slow ones) for the cost of one connection.
   */
  relaysPerSecond: number;
}

export type QuotaName = keyof QuotaLimits;

/** The environment variable of each limit: what a refusal names. */
export const QUOTA_ENV: Readonly<Record<QuotaName, string>> = {
  agentsPerOwner: 'CAM_MAX_AGENTS_PER_OWNER',
  agentsPerServiceOwner: 'CAM_MAX_AGENTS_PER_SERVICE',
  zonesPerPrincipal: 'CAM_MAX_ZONES_PER_PRINCIPAL',
  operationsPerPrincipal: 'CAM_MAX_OPERATIONS_PER_PRINCIPAL',
  connectionsPerPrincipal: 'CAM_MAX_CONNECTIONS_PER_PRINCIPAL',
  subscribedAgentsPerConnection: 'CAM_MAX_SUBSCRIBED_AGENTS',
  commandsPerSecond: 'CAM_MAX_COMMANDS_PER_SECOND',
  statesPerAgentPerSecond: 'CAM_MAX_STATES_PER_AGENT_PER_SECOND',
  relaysPerSecond: 'CAM_MAX_RELAYS_PER_SECOND',
};

export const QUOTA_NAMES = Object.keys(QUOTA_ENV) as QuotaName[];

export const DEFAULT_QUOTAS: Readonly<QuotaLimits> = Object.freeze({
  agentsPerOwner: 2_000,
  agentsPerServiceOwner: 20_000,
  zonesPerPrincipal: 1_000,
  operationsPerPrincipal: 100,
  connectionsPerPrincipal: 500,
  subscribedAgentsPerConnection: 50_000,
  commandsPerSecond: 200,
  statesPerAgentPerSecond: 1_000,
  relaysPerSecond: 500,
});

/** The limits from the environment (each a positive integer), the defaults for those unset. */
export function quotaLimitsFromEnv(env: NodeJS.ProcessEnv = process.env): QuotaLimits {
  const limits: QuotaLimits = { ...DEFAULT_QUOTAS };
  for (const name of QUOTA_NAMES) {
    const raw = env[QUOTA_ENV[name]];
    if (raw === undefined || raw === '') continue;
    const value = Number(raw);
    if (!Number.isSafeInteger(value) || value <= 0) {
      throw new RangeError(`${QUOTA_ENV[name]} must be a positive integer, got '${raw}'`);
    }
    limits[name] = value;
  }
  return limits;
}

/** CAM_HELD_TTL: a duration, `600` (seconds) or with a unit (`500ms`, `90s`, `10m`, `1h`). */
export function heldTtlFromEnv(raw: string | undefined): number | undefined {
  if (raw === undefined || raw === '') return undefined;
  const m = /^(\d+(?:\.\d+)?)(ms|s|m|h)?$/.exec(raw.trim());
  const unit = { ms: 1, s: 1_000, m: 60_000, h: 3_600_000 } as const;
  const ms = m ? Number(m[1]) * unit[(m[2] ?? 's') as keyof typeof unit] : NaN;
  if (!(ms >= 1)) throw new RangeError(`CAM_HELD_TTL must be a duration such as 600 (seconds), 90s, 10m or 1h, got '${raw}'`);
  return ms;
}

/** The SignalR layer's limits that a deployment sets from the environment (each a positive integer). */
export const SIGNALR_LIMIT_ENV = {
  maxQueuedBytes: 'CAM_MAX_QUEUED_BYTES',
  maxConnections: 'CAM_MAX_CONNECTIONS',
  maxPendingNegotiates: 'CAM_MAX_PENDING_NEGOTIATES',
  maxPendingNegotiatesPerAddress: 'CAM_MAX_PENDING_NEGOTIATES_PER_ADDRESS',
} as const;

export function signalrLimitsFromEnv(env: NodeJS.ProcessEnv = process.env): Partial<Record<keyof typeof SIGNALR_LIMIT_ENV, number>> {
  const out: Partial<Record<keyof typeof SIGNALR_LIMIT_ENV, number>> = {};
  for (const [option, name] of Object.entries(SIGNALR_LIMIT_ENV) as [keyof typeof SIGNALR_LIMIT_ENV, string][]) {
    const raw = env[name];
    if (raw === undefined || raw === '') continue;
    const value = Number(raw);
    if (!Number.isSafeInteger(value) || value <= 0) throw new RangeError(`${name} must be a positive integer, got '${raw}'`);
    out[option] = value;
  }
  return out;
}

/** Counts refusals by limit (CamMetrics.quotaRefused). */
export interface QuotaCounter {
  quotaRefused(limit: string): void;
}

/** A token bucket on the hub's Clock: `rate` tokens per second, holding at most `burst` (full at first). */
export class TokenBucket {
  tokens: number;
  at: number;

  constructor(
    private readonly rate: number,
    now: number,
    private readonly burst = rate,
  ) {
    this.tokens = burst;
    this.at = now;
  }

  take(now: number): boolean {
    return takeToken(this, now, this.rate, this.burst);
  }
}

/** Takes one token from a bucket's fields at `now` (ms): refilled at `rate` per second up to `burst`. */
function takeToken(bucket: { tokens: number; at: number }, now: number, rate: number, burst: number): boolean {
  if (now > bucket.at) {
    bucket.tokens = Math.min(burst, bucket.tokens + ((now - bucket.at) * rate) / 1000);
    bucket.at = now;
  }
  if (bucket.tokens < 1) return false;
  bucket.tokens--;
  return true;
}

/** One batch's StateRate: a bucket per agent of `rate` states per second, bursts of twice that, at one time `now`. */
class BatchRate implements StateRate {
  readonly over: string[] = [];
  private readonly burst: number;

  constructor(
    private readonly connectionId: string,
    private readonly table: Map<string, TokenBucket>,
    private readonly rate: number,
    private readonly now: number,
  ) {
    this.burst = 2 * rate;
  }

  takeIn(cell: RateCell, agentId: string): boolean {
    if (cell.rateOf !== this.connectionId) {
      // A bucket of another connection (or none yet): this one's starts full.
      cell.rateOf = this.connectionId;
      cell.tokens = this.burst;
      cell.at = this.now;
    }
    if (takeToken(cell, this.now, this.rate, this.burst)) return true;
    this.over.push(agentId);
    return false;
  }

  take(agentId: string): boolean {
    let bucket = this.table.get(agentId);
    if (!bucket) this.table.set(agentId, (bucket = new TokenBucket(this.rate, this.now, this.burst)));
    if (bucket.take(this.now)) return true;
    this.over.push(agentId);
    return false;
  }
}

interface ConnectionUse {
  readonly principal: string;
  subscribed?: Set<string>;
  commands?: TokenBucket;
  relays?: TokenBucket;
  states?: Map<string, TokenBucket>;
}

export class Quotas {
  private readonly byConnection = new Map<string, ConnectionUse>();
  private readonly connectionsOf = new Map<string, number>();
  private readonly zonesOf = new Map<string, Set<string>>();
  private readonly operationsOf = new Map<string, Set<string>>();

  constructor(
    readonly limits: Readonly<QuotaLimits>,
    private readonly clock: Clock,
    private readonly counter: QuotaCounter,
  ) {}

  /** Throws the refusal: `<Method>: quota: <what> (limit VAR=value)`, counted by limit. */
  private refuse(name: QuotaName, method: string, what: string, agentIds?: readonly string[]): never {
    this.counter.quotaRefused(QUOTA_ENV[name]);
    throw new CamError('quota', `${method}: quota: ${what} (limit ${QUOTA_ENV[name]}=${this.limits[name]})`, agentIds);
  }

  /** A connection opened: refused (an error text) past the principal's connection limit. */
  connectionOpened(connectionId: string, principal: string): string | undefined {
    const open = this.connectionsOf.get(principal) ?? 0;
    if (open >= this.limits.connectionsPerPrincipal) {
      this.counter.quotaRefused(QUOTA_ENV.connectionsPerPrincipal);
      return `quota: principal '${principal}' has ${open} open connections (limit ${QUOTA_ENV.connectionsPerPrincipal}=${this.limits.connectionsPerPrincipal})`;
    }
    this.connectionsOf.set(principal, open + 1);
    this.byConnection.set(connectionId, { principal });
    return undefined;
  }

  connectionClosed(connectionId: string): void {
    const use = this.byConnection.get(connectionId);
    if (!use) return;
    this.byConnection.delete(connectionId);
    const open = (this.connectionsOf.get(use.principal) ?? 1) - 1;
    if (open <= 0) this.connectionsOf.delete(use.principal);
    else this.connectionsOf.set(use.principal, open);
  }

  private use(connectionId: string): ConnectionUse {
    let use = this.byConnection.get(connectionId);
    // A connection the hub did not see open (an in-process test host): counted under its own id.
    if (!use) this.byConnection.set(connectionId, (use = { principal: connectionId }));
    return use;
  }

  agentLimit(kind: OwnerKind): { name: QuotaName; limit: number } {
    const name: QuotaName = kind === 'service' || kind === 'worker' ? 'agentsPerServiceOwner' : 'agentsPerOwner';
    return { name, limit: this.limits[name] };
  }

  /** Before a new agent is announced: `live` is how many the owner holds now. */
  checkAnnounce(ownerId: string, kind: OwnerKind, live: number): void {
    const { name, limit } = this.agentLimit(kind);
    if (live >= limit) this.refuse(name, 'Announce', `owner '${ownerId}' has ${live} live agents`);
  }

  /** Before Subscribe: the connection's distinct subscribed agent ids may not pass the limit. */
  subscribe(connectionId: string, subscription: Subscription): void {
    const ids = subscription.agentIds;
    if (!ids || ids.length === 0) return;
    const use = this.use(connectionId);
    const set = (use.subscribed ??= new Set());
    let added = 0;
    for (const id of ids) if (!set.has(id)) added++;
    const limit = this.limits.subscribedAgentsPerConnection;
    if (set.size + added > limit) {
      this.refuse('subscribedAgentsPerConnection', 'Subscribe', `agentIds: this connection would subscribe to ${set.size + added} agent ids`);
    }
    for (const id of ids) set.add(id);
  }

  unsubscribe(connectionId: string, subscription: Subscription): void {
    const set = this.byConnection.get(connectionId)?.subscribed;
    if (!set) return;
    if (!subscription.agentIds) set.clear();
    else for (const id of subscription.agentIds) set.delete(id);
  }

  /** One command from the connection: refused past the rate. */
  command(connectionId: string): void {
    const use = this.use(connectionId);
    const bucket = (use.commands ??= new TokenBucket(this.limits.commandsPerSecond, this.clock.now()));
    if (!bucket.take(this.clock.now())) {
      this.refuse('commandsPerSecond', 'SendCommand', `more than ${this.limits.commandsPerSecond} commands per second on this connection`);
    }
  }

  /** One relayed message (`method` names it) from the connection: refused past the rate. */
  relay(connectionId: string, method: string): void {
    const use = this.use(connectionId);
    const now = this.clock.now();
    const rate = this.limits.relaysPerSecond;
    const bucket = (use.relays ??= new TokenBucket(rate, now, 2 * rate));
    if (!bucket.take(now)) {
      this.refuse('relaysPerSecond', method, `more than ${rate} relayed messages (advisories, vertiports, slots, slot requests) per second on this connection`);
    }
  }

  /**
   * The per-agent state rate of one connection for one batch, taken by the store as it finds each
   * state's agent (WorldStore.applyStates): an agent the connection holds keeps its bucket in the
   * store's cell beside it (no lookup of its own), any other id in a table of the connection's.
   */
  stateRate(connectionId: string): StateRate {
    const use = this.use(connectionId);
    const buckets = (use.states ??= new Map());
    // States for ids the connection does not hold are refused by the store, but still get a bucket here:
    // past what any owner may hold, start afresh rather than grow (memory stays bounded; rates reset).
    if (buckets.size > this.limits.agentsPerServiceOwner) buckets.clear();
    return new BatchRate(connectionId, buckets, this.limits.statesPerAgentPerSecond, this.clock.now());
  }

  /** The states within each agent's rate, and the ids of agents whose states were over it (no store: every id by the connection's table). */
  admitStates(connectionId: string, states: readonly AgentState[]): { admitted: readonly AgentState[]; over: readonly string[] } {
    const rate = this.stateRate(connectionId);
    let admitted: AgentState[] | undefined;
    for (let i = 0; i < states.length; i++) {
      if (rate.take(states[i].id)) admitted?.push(states[i]);
      else admitted ??= states.slice(0, i);
    }
    return { admitted: admitted ?? states, over: rate.over };
  }

  /** The refusal of states that were over their rate (the admitted ones went through), counted once. */
  statesRefusal(over: readonly string[], topic: string): { message: string; agentIds: string[] } {
    this.counter.quotaRefused(QUOTA_ENV.statesPerAgentPerSecond);
    const name = QUOTA_ENV.statesPerAgentPerSecond;
    return {
      message: `${topic}: quota: more than ${this.limits.statesPerAgentPerSecond} states per second for agent '${over[0]}'${over.length > 1 ? ` (${over.length} states refused)` : ''} (limit ${name}=${this.limits.statesPerAgentPerSecond})`,
      agentIds: [...new Set(over)].slice(0, 5_000),
    };
  }

  zone(principal: string, zone: NoFlyZone): void {
    this.track(this.zonesOf, principal, zone.id, zone.active, 'zonesPerPrincipal', 'PublishNoFlyZone', 'active no-fly zones');
  }

  operation(principal: string, operation: SarOperation): void {
    this.track(this.operationsOf, principal, operation.id, operation.status !== 'ended', 'operationsPerPrincipal', 'PublishSarOperation', 'open SAR operations');
  }

  private track(table: Map<string, Set<string>>, principal: string, id: string, open: boolean, name: QuotaName, method: string, what: string): void {
    let ids = table.get(principal);
    if (!open) {
      ids?.delete(id);
      return;
    }
    if (ids?.has(id)) return;
    const count = ids?.size ?? 0;
    if (count >= this.limits[name]) this.refuse(name, method, `principal '${principal}' has ${count} ${what}`);
    if (!ids) table.set(principal, (ids = new Set()));
    ids.add(id);
  }
}

// ---- the CAM hub's calls, kept here so the hub's handlers stay one line each ----

/**
 * Whose quota a connection counts against: its principal's subject; anonymous connections (all of
 * one subject) by remote address; without a principal (an in-process test host), the connection.
 */
export function principalKeyOf(context: Pick<HubCallerContext, 'user' | 'connectionId'>): string {
  const principal = principalFromUser(context.user);
  if (!principal) return `connection:${context.connectionId}`;
  if (!principal.anonymous) return principal.sub;
  const address = (context.user as { remoteAddress?: unknown } | undefined)?.remoteAddress;
  return typeof address === 'string' ? `${principal.sub}@${address}` : principal.sub;
}

/** onConnected: counts the connection against its principal, or aborts it naming the limit. */
export function quotaConnected(quotas: Quotas, context: HubCallerContext): void {
  const refusal = quotas.connectionOpened(context.connectionId, principalKeyOf(context));
  if (refusal) context.abort(refusal);
}

/** Announce: a new agent (not one the owner holds already) must fit the owner's live-agent limit. */
export async function quotaForAnnounce(quotas: Quotas, store: WorldStore, session: Session, agentId: string): Promise<void> {
  const existing = await store.getAgent(agentId);
  if (existing && existing.ownerId === session.ownerId) return;
  const live = (await store.agentsOfConnection(session.connectionId)).length;
  quotas.checkAnnounce(session.ownerId, session.ownerKind, live);
}
