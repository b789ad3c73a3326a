// Sample messages for the unit tests (no hub needed to import them).
import type { AgentAnnouncement, AgentState, OwnerKind } from '@cam/protocol';

export function state(id: string, seq: number, extra: Partial<AgentState> = {}): AgentState {
  return { id, seq, t: seq * 0.1, position: [seq, 0, 50], velocity: [1, 0, 0], attitude: [0, 0, 0], mode: 'hold', ...extra };
}

export function announcement(id: string, ownerId: string, ownerKind: OwnerKind = 'tab'): AgentAnnouncement {
  return { id, type: 'quadrotor', ownerId, ownerKind, name: `Agent ${id}`, state: state(id, 0) };
}
