import type { AgentAnnouncement, OwnershipChanged, RemovalReason } from '@cam/protocol';
import type { CloseKind } from '../signalr/close';
import { CamError } from './errors';
import type { Fanout } from './fanout';
import type { Session } from './session';
import type { AgentRecord, OwnerRef, TransferExpectation, WorldStore } from './store';

// Who owns which agent, and what happens when an owner goes away. The hand-over to workers plugs in
// as a HandoverPolicy: the hub calls `ownerGone` from its one disconnect path.

/** An owner's connection ended. */
export interface OwnerGone {
  readonly session: Session;
  /** The agents held by that connection at the time. */
  readonly agents: AgentRecord[];
  /** True for a clean close; false for an abrupt loss (a grace period before hand-over fits there). */
  readonly clean: boolean;
  /** Why the connection ended, when it did not end cleanly (the SignalR layer's message). */
  readonly cause?: string;
  /** Why the connection ended, as the SignalR layer's typed kind (branch on this, not on `cause`). */
  readonly closeKind?: CloseKind;
}

export interface HandoverPolicy {
  ownerGone(event: OwnerGone, ownership: OwnershipService): Promise<void>;
  /** A connection said Hello (a worker with capacity, or an owner coming back for its agents). */
  ownerArrived?(session: Session, ownership: OwnershipService): Promise<void>;
  /** An owner hands some of its agents over on purpose (ReleaseAgents). */
  released?(session: Session, agents: AgentRecord[], ownership: OwnershipService): Promise<void>;
}

/** With no worker to adopt them, an owner's agents leave with it. */
export const removeOnOwnerLeft: HandoverPolicy = {
  async ownerGone(event, ownership) {
    for (const record of event.agents) await ownership.remove(record.announcement.id, 'owner-left');
  },
};

export function ownerOf(session: Session): OwnerRef {
  return { ownerId: session.ownerId, ownerKind: session.ownerKind, connectionId: session.connectionId };
}

/** Told of every ownership change (the metrics count hand-overs by reason). */
export interface OwnershipObserver {
  changed(event: OwnershipChanged): void;
}

export class OwnershipService {
  constructor(
    readonly store: WorldStore,
    readonly fanout: Fanout,
    private policy: HandoverPolicy = removeOnOwnerLeft,
    private readonly observer?: OwnershipObserver,
  ) {}

  /** Replaces the policy (the worker hand-over installs its own). */
  setPolicy(policy: HandoverPolicy): void {
    this.policy = policy;
  }

  /** Registers or re-announces an agent for the caller and tells subscribers; returns its epoch. */
  async announce(session: Session, announcement: AgentAnnouncement): Promise<number> {
    const result = await this.store.claimAgent(announcement, ownerOf(session));
    if (!result.ok) {
      throw new CamError(
        'conflict',
        `AgentAnnouncement: id: agent '${announcement.id}' is already owned by '${result.current.ownerId}'`,
      );
    }
    const { record, previous } = result;
    this.fanout.publishEvent('AgentAnnouncement', record.announcement, { agentId: announcement.id });
    if (previous && previous.epoch !== record.epoch) {
      this.changed(record, previous, 'reclaimed');
    }
    return record.epoch;
  }

  /**
   * Gives an agent to a new owner: epoch + 1, OwnershipChanged to subscribers. The new owner must
   * be told the agent's snapshot by the caller (it knows how it reaches its workers). With `expected`,
   * only while the agent is still on that connection and epoch.
   */
  async transfer(agentId: string, to: OwnerRef, reason: OwnershipChanged['reason'], expected?: TransferExpectation): Promise<AgentRecord | undefined> {
    const previous = await this.store.getAgent(agentId);
    if (!previous) return undefined;
    // Never from another record than the one read here (or the caller's, when it gives one).
    const record = await this.store.transferAgent(agentId, to, expected ?? { connectionId: previous.connectionId, epoch: previous.epoch });
    if (record) this.changed(record, previous, reason);
    return record;
  }

  /** Removes an agent on the hub's own authority and tells subscribers. */
  async remove(agentId: string, reason: RemovalReason, by?: string): Promise<boolean> {
    const result = await this.store.removeAgent(agentId, null);
    if (!result.ok) return false;
    this.fanout.publishEvent('AgentRemoved', by ? { id: agentId, reason, by } : { id: agentId, reason }, { agentId });
    return true;
  }

  /** After Hello: the policy may hand agents to the new connection. */
  async ownerArrived(session: Session): Promise<void> {
    await this.policy.ownerArrived?.(session, this);
  }

  /** ReleaseAgents: only the caller's own agents, and only with a policy that can take them. */
  async release(session: Session, ids: readonly string[]): Promise<void> {
    if (!this.policy.released) throw new CamError('conflict', 'ReleaseAgents: this hub has no worker hand-over; remove the agents instead');
    const records: AgentRecord[] = [];
    for (const [index, id] of ids.entries()) {
      const record = await this.store.getAgent(id);
      if (!record) throw new CamError('unknown-agent', `ReleaseAgents: ids.${index}: no agent '${id}'`);
      if (record.connectionId !== session.connectionId) {
        throw new CamError('not-owner', `ReleaseAgents: ids.${index}: agent '${id}' is owned by '${record.ownerId}', not by this connection of '${session.ownerId}'`);
      }
      records.push(record);
    }
    await this.policy.released(session, records, this);
  }

  /** The one disconnect path: every owner connection that ends comes through here. */
  async connectionClosed(session: Session, clean: boolean, cause?: string, closeKind?: CloseKind): Promise<void> {
    const agents = await this.store.agentsOfConnection(session.connectionId);
    if (agents.length === 0) return;
    await this.policy.ownerGone({ session, agents, clean, ...(cause === undefined ? {} : { cause }), ...(closeKind === undefined ? {} : { closeKind }) }, this);
  }

  private changed(record: AgentRecord, previous: AgentRecord, reason: OwnershipChanged['reason']): void {
    const event: OwnershipChanged = {
      id: record.announcement.id,
      ownerId: record.ownerId,
      ownerKind: record.ownerKind,
      epoch: record.epoch,
      reason,
    };
    if (previous.ownerId !== record.ownerId) event.previousOwnerId = previous.ownerId;
    this.fanout.publishEvent('OwnershipChanged', event, { agentId: record.announcement.id });
    this.observer?.changed(event);
  }
}
