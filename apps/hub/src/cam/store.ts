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
import type { RejectReason } from './errors';
import type { Session } from './session';

// The world's registry behind an interface: the in-memory store serves one hub process; a shared
// store (Redis) lets several processes serve one world. Every method that checks and then changes
// a record is one call, so a shared implementation can make it atomic.

/** An owner as the registry knows it: stable identity plus the live connection that speaks for it. */
export interface OwnerRef {
  readonly ownerId: string;
  readonly ownerKind: OwnerKind;
  readonly connectionId: string;
}

/**
 * Everything the hub keeps about one agent (also what a new owner needs to take it over).
 *
 * Every field but `state` and `stateAt` is fixed for the life of a record object: a change of owner,
 * epoch, command or home gives the agent a new record. A new state does not: the memory store writes
 * `state` and `stateAt` into the record it holds (both in one call), so a reader that keeps a record
 * sees the agent's newest state for as long as the record is the agent's current one, and the last
 * state it had once it was replaced or removed. (The Redis store reads a fresh object each time.)
 */
export interface AgentRecord {
  readonly announcement: AgentAnnouncement;
  readonly state: AgentState;
  /** Hub time (ms) at which `state` was stored: a new owner extrapolates from it. */
  readonly stateAt?: number;
  /** The last command addressed to the agent: the active one. */
  readonly command?: Command;
  readonly ownerId: string;
  readonly ownerKind: OwnerKind;
  readonly connectionId: string;
  /** Ownership epoch: starts at 1, grows by one on every change of owner or owner connection. */
  readonly epoch: number;
  /** Hand-over record: the owner an adopted agent goes back to when it returns (set by the worker hand-over). */
  readonly home?: string;
}

/** What a transfer expects to find (the record its decision was taken on). */
export interface TransferExpectation {
  readonly connectionId: string;
  readonly epoch: number;
}

export type ClaimResult =
  | { ok: true; record: AgentRecord; created: boolean; previous?: AgentRecord }
  | { ok: false; current: AgentRecord };

export interface StateRefusal {
  /** Index of the state in the batch. */
  readonly index: number;
  readonly reason: RejectReason;
  readonly message: string;
}

export interface ApplyStatesResult {
  /** The stored states in batch order: the batch itself when all were (callers only read it). */
  readonly accepted: readonly AgentState[];
  readonly refused: readonly StateRefusal[];
}

/**
 * A token bucket's fields kept by a store beside an agent it holds, so that the per-agent state rate
 * (quotas.ts) costs no lookup of its own: the store finds them with the agent, the rate reads and
 * writes them, the store only keeps them (for as long as it holds the agent, whatever its record).
 */
export interface RateCell {
  /** The connection whose bucket these fields are (the bucket starts full for another one). */
  rateOf: string | undefined;
  tokens: number;
  at: number;
}

/** One connection's per-agent state rate over one batch (Quotas.stateRate). */
export interface StateRate {
  /** Takes one state of an agent the connection holds from the bucket in `cell`; false: over the rate. */
  takeIn(cell: RateCell, agentId: string): boolean;
  /** Takes one state of an agent the store keeps no cell for on this connection (unknown, or held by another). */
  take(agentId: string): boolean;
  /** The ids of the states that were over the rate, in batch order. */
  readonly over: readonly string[];
}

export type RemoveResult =
  | { ok: true; record: AgentRecord }
  | { ok: false; reason: RejectReason; message: string };

/**
 * Who publishes a zone or an operation. A record of another owner is replaced only with `override`
 * (an operator), or by a service when no service published it (services run the operations that
 * operators announce): a service's records are its own.
 */
export interface Issuer {
  readonly ownerId: string;
  readonly ownerKind: OwnerKind;
  readonly override: boolean;
}

export type PutResult = { ok: true } | { ok: false; issuedBy: string };

/** What the hub keeps about an ownerId: its secret, and the authenticated subject bound to it. */
export interface OwnerRecord {
  readonly ownerId: string;
  readonly token: string;
  /** The JWT `sub` of the principal that first claimed the id (unset for anonymous claims). */
  readonly sub?: string;
}

export interface OwnerClaim {
  readonly ownerId: string;
  /** The token presented with the claim (Hello.ownerToken). */
  readonly presented?: string;
  /** The claimant's authenticated subject (undefined for anonymous connections). */
  readonly sub?: string;
  /** A new token, used only when the id is unknown (the store never derives one). */
  readonly fresh: string;
}

export type OwnerClaimResult =
  | { ok: true; token: string; created: boolean }
  | { ok: false; why: 'token' | 'subject'; boundTo?: string };

export interface WorldContents {
  readonly agents: AgentRecord[];
  readonly zones: NoFlyZone[];
  readonly convoys: ConvoyPlan[];
  readonly operations: SarOperation[];
}

export interface WorldStore {
  readonly world: WorldDescription;

  /**
   * Creates the agent, or updates it when `owner` already owns it by ownerId (a re-announce on the
   * same connection keeps the epoch; from a new connection of the same owner it is a reclaim and
   * the epoch grows). Another owner's agent is not touched: `{ ok: false, current }`.
   */
  claimAgent(announcement: AgentAnnouncement, owner: OwnerRef): Promise<ClaimResult>;
  /**
   * Stores each state whose agent `owner` holds on its current connection and epoch; refuses the others.
   * With `rate`, every state is first taken from its agent's rate: one over it is neither stored nor
   * refused (it is in `rate.over`), as though it had not been in the batch; refusal indices stay those of `states`.
   */
  applyStates(states: readonly AgentState[], owner: OwnerRef, rate?: StateRate): Promise<ApplyStatesResult>;
  /** Records the agent's active command; undefined when the agent does not exist. */
  setCommand(agentId: string, command: Command): Promise<AgentRecord | undefined>;
  /** Removes the agent; with an owner, only when that owner holds it (null: the hub itself removes it). */
  removeAgent(agentId: string, owner: OwnerRef | null): Promise<RemoveResult>;
  /**
   * Gives the agent to a new owner with epoch + 1 (the hand-over seam). With `expected`, only while
   * the agent is still on that connection and epoch (a decision taken on a record read earlier, which
   * another hub process may have changed meanwhile); undefined otherwise.
   */
  transferAgent(agentId: string, to: OwnerRef, expected?: TransferExpectation): Promise<AgentRecord | undefined>;
  getAgent(agentId: string): Promise<AgentRecord | undefined>;
  agentsOfConnection(connectionId: string): Promise<AgentRecord[]>;
  countAgentsByOwnerKind(): Promise<Partial<Record<OwnerKind, number>>>;

  /**
   * Active zones are kept; an inactive one is deleted (it was lifted). With an issuer, a zone of the
   * same id published by another owner is left alone unless the issuer may override it.
   */
  putZone(zone: NoFlyZone, issuer?: Issuer): Promise<PutResult>;
  /** Ended operations are deleted; an issuer is checked as for zones. */
  putOperation(operation: SarOperation, issuer?: Issuer): Promise<PutResult>;
  /** Disbanded convoys are deleted. */
  putConvoy(plan: ConvoyPlan): Promise<void>;

  /** Everything live, for a snapshot; agents restricted to `agentIds` when given. */
  contents(agentIds?: ReadonlySet<string>): Promise<WorldContents>;

  /**
   * Claims an ownerId in one call: an unknown id gets a record with `claim.fresh` as its token; a
   * known one needs the same token (compared in constant time) or the bound subject, else nothing
   * changes. Records are kept for the life of the store (see docs/security.md).
   */
  claimOwner(claim: OwnerClaim): Promise<OwnerClaimResult>;
  getOwner(ownerId: string): Promise<OwnerRecord | undefined>;

  /** Hand-over records: sets (or with undefined clears) the agent's `home`; nothing for an unknown agent. */
  setHome(agentId: string, ownerId: string | undefined): Promise<void>;
  /** Agents the hub holds because no worker had room, with the hub time each was first held. */
  heldAgents(): Promise<Map<string, number>>;
  /** Records agents as held since the given times; one already held keeps its time. */
  holdAgents(since: ReadonlyMap<string, number>): Promise<void>;
  unholdAgents(agentIds: readonly string[]): Promise<void>;

  /**
   * Service leases (leases.ts): takes the lease for `holder` when it is free, expired or already
   * `holder`'s (a renewal), for `ttlMs`; otherwise says who holds it. Atomic: two callers never both hold one.
   */
  acquireLease(kind: LeaseKind, id: string, holder: string, ttlMs: number): Promise<LeaseResult>;
  /** Gives a lease up; only its holder can (false otherwise). */
  releaseLease(kind: LeaseKind, id: string, holder: string): Promise<boolean>;

  /** Live sessions (in every hub process), e.g. to find a worker with spare capacity. */
  putSession(session: Session): Promise<void>;
  deleteSession(connectionId: string): Promise<void>;
  listSessions(): Promise<Session[]>;
}
