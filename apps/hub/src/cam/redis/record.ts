import type { AgentAnnouncement, AgentState, Command, OwnerKind } from '@cam/protocol';
import type { AgentRecord } from '../store';
import type { Reply } from './runner';

// An agent's hash (scripts.ts has the fields) to an AgentRecord and back.

/** A flat HGETALL reply to field -> value. */
export function fieldsOf(reply: Reply | Record<string, string> | undefined): Map<string, string> {
  const fields = new Map<string, string>();
  // A script's HGETALL is a flat list; the client's own HGETALL is already an object.
  if (reply && typeof reply === 'object' && !Array.isArray(reply)) return new Map(Object.entries(reply));
  if (!Array.isArray(reply)) return fields;
  for (let i = 0; i + 1 < reply.length; i += 2) fields.set(String(reply[i]), String(reply[i + 1]));
  return fields;
}

/** The record of a hash, or undefined when the hash is empty (no such agent). */
export function recordOf(reply: Reply | Record<string, string> | undefined): AgentRecord | undefined {
  const f = fieldsOf(reply);
  const announced = f.get('a');
  if (announced === undefined) return undefined;
  const ownerId = f.get('o')!;
  const ownerKind = f.get('k') as OwnerKind;
  const epoch = Number(f.get('e'));
  const stateAt = f.get('t');
  const command = f.get('c');
  const home = f.get('h');
  const announcement = JSON.parse(announced) as AgentAnnouncement;
  return {
    announcement: { ...announcement, ownerId, ownerKind, epoch },
    state: JSON.parse(f.get('s') ?? JSON.stringify(announcement.state)) as AgentState,
    ...(stateAt !== undefined ? { stateAt: Number(stateAt) } : {}),
    ...(command !== undefined ? { command: JSON.parse(command) as Command } : {}),
    ownerId,
    ownerKind,
    connectionId: f.get('n')!,
    epoch,
    ...(home !== undefined ? { home } : {}),
  };
}
