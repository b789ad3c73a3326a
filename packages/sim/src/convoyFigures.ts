import type { Vec3 } from '@cam/protocol';

// The figures of a convoy at one instant, with the report's definitions: cohesion is the largest
// distance between two members (the group's diameter), polarisation the length of the mean unit
// velocity of members faster than 0.5 m/s (1: all aligned; 0 when none moves), and the closest pair.
// The headless runner's report and the web app's metrics panel both take them from here.

export interface MemberState {
  readonly id: string;
  readonly position: Vec3;
  readonly velocity: Vec3;
}

export interface ConvoyInstant {
  diameter: number;
  polarisation: number;
  /** The closest distance between two members (Infinity with fewer than two), and which two. */
  closest: number;
  between: [string, string] | null;
}

/** Members slower than this do not count towards polarisation (a hovering member has no heading). */
export const POLARISATION_MIN_SPEED = 0.5;

export function convoyInstant(members: readonly MemberState[]): ConvoyInstant {
  let diameter = 0;
  let closest = Infinity;
  let between: [string, string] | null = null;
  for (let i = 0; i < members.length; i++) {
    for (let j = i + 1; j < members.length; j++) {
      const a = members[i].position;
      const b = members[j].position;
      const d = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
      if (d > diameter) diameter = d;
      if (d < closest) {
        closest = d;
        between = [members[i].id, members[j].id];
      }
    }
  }
  let sx = 0;
  let sy = 0;
  let sz = 0;
  let n = 0;
  for (const m of members) {
    const v = m.velocity;
    const s = Math.hypot(v[0], v[1], v[2]);
    if (s < POLARISATION_MIN_SPEED) continue;
    sx += v[0] / s;
    sy += v[1] / s;
    sz += v[2] / s;
    n++;
  }
  return { diameter, polarisation: n > 0 ? Math.hypot(sx, sy, sz) / n : 0, closest, between };
}
