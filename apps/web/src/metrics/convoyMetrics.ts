import type { AgentState, ConvoyPlan } from '@cam/protocol';

// Convoy figures with the definitions of the headless runner's report (services' runner/metrics.ts,
// whose maths sits inside its tally class, so it is restated here rather than imported the wrong
// way): cohesion is the largest distance between two members (the group's diameter), polarisation
// the length of the mean unit velocity of members moving faster than 0.5 m/s (1: all aligned, 0
// when none moves), minimum separation the closest distance between two members.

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
  let diameter = 0;
  let closest = Infinity;
  for (let i = 0; i < members.length; i++) {
    for (let j = i + 1; j < members.length; j++) {
      const a = members[i].position;
      const b = members[j].position;
      const d = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
      if (d > diameter) diameter = d;
      if (d < closest) closest = d;
    }
  }
  let sx = 0;
  let sy = 0;
  let sz = 0;
  let n = 0;
  for (const m of members) {
    const v = m.velocity;
    const s = Math.hypot(v[0], v[1], v[2]);
    if (s < 0.5) continue;
    sx += v[0] / s;
    sy += v[1] / s;
    sz += v[2] / s;
    n++;
  }
  return { cohesion: diameter, polarisation: n > 0 ? Math.hypot(sx, sy, sz) / n : 0, minSeparation: closest };
}
