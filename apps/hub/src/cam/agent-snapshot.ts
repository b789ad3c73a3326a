import type { AgentSnapshot } from '@cam/protocol';
import type { AgentRecord } from './store';

// The one place an agent record becomes what clients are told about the agent: a worker adopts from
// it (AdoptAgents) and every WorldSnapshot lists it with the epoch added.

/** Announcement, last state, active command and the hub time of that state. */
export function snapshotOf(record: AgentRecord): AgentSnapshot {
  const snapshot: AgentSnapshot = { announcement: record.announcement, state: record.state };
  if (record.command) snapshot.command = record.command;
  if (record.stateAt !== undefined) snapshot.receivedAt = record.stateAt;
  return snapshot;
}
