import type { AgentState, ConvoyPlan } from '@cam/protocol';
import { convoyInstant } from '@cam/sim';

// Convoy figures with the definitions of the headless runner's report (both take the maths from
// @cam/sim's convoyInstant): cohesion is the group's diameter, polarisation the length of the mean
// unit velocity of moving members, minimum separation the closest distance between two members.

export interface ConvoyFigures {
  cohesion: number;
  polarisation: number;
  minSeparation: number;
}

export function convoyFigures(plan: ConvoyPlan, byId: ReadonlyMap<string, AgentState>): ConvoyFigures | undefined {
  const members: AgentState[] = [];
  for (const id of plan.members) {
    const s = byId.get(id);
    if (s) members.push(s);
  }
  if (members.length === 0) return undefined;
  const now = convoyInstant(members);
  return { cohesion: now.diameter, polarisation: now.polarisation, minSeparation: now.closest };
}
