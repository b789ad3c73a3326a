import type { AgentState } from '@cam/protocol';
import type { RejectReason } from './errors';
import type { AgentRecord, OwnerRef } from './store';

// Ownership rules shared by every WorldStore implementation, so they cannot drift apart.

export interface RuleViolation {
  readonly reason: RejectReason;
  /** `<field>: <problem>`; the caller prefixes the topic and the field's position. */
  readonly detail: string;
}

/** Why `owner` may not publish `state` for `record` (undefined: it may). */
export function stateViolation(record: AgentRecord | undefined, state: AgentState, owner: OwnerRef): RuleViolation | undefined {
  if (!record) return { reason: 'unknown-agent', detail: `id: no agent '${state.id}'; announce it first` };
  const ownerError = ownerViolation(record, owner);
  if (ownerError) return ownerError;
  if (state.epoch !== undefined && state.epoch !== record.epoch) {
    return {
      reason: 'stale-epoch',
      detail: `epoch: ${state.epoch} is not the current ownership epoch ${record.epoch} of agent '${record.announcement.id}'`,
    };
  }
  return undefined;
}

/** Why `owner` may not act as the owner of `record` (undefined: it may). */
export function ownerViolation(record: AgentRecord, owner: OwnerRef): RuleViolation | undefined {
  // The announcement is read only to word a refusal: on the hot path (every state) it would be one
  // more object fetched from memory per state.
  if (record.ownerId !== owner.ownerId) {
    return { reason: 'not-owner', detail: `id: agent '${record.announcement.id}' is owned by '${record.ownerId}', not by '${owner.ownerId}'` };
  }
  if (record.connectionId !== owner.connectionId) {
    return {
      reason: 'not-owner',
      detail: `id: agent '${record.announcement.id}' is held by another connection of '${owner.ownerId}'; announce it again to reclaim it`,
    };
  }
  return undefined;
}
