import type { Vec3 } from '@cam/protocol';

// Where a new owner picks up a waypoint list it did not start: the waypoint at the end of the leg
// nearest to the agent. Leg 0 is the first waypoint itself (the approach to it), leg i joins
// waypoint i-1 and waypoint i. Ties go to the earlier leg, so a list that starts at the agent's own
// position (what AgentHost.snapshot hands out) resumes exactly where it was.

export function resumeIndex(waypoints: readonly Vec3[], p: ArrayLike<number>): number {
  let best = 0;
  let bestD = Math.hypot(waypoints[0][0] - p[0], waypoints[0][1] - p[1], waypoints[0][2] - p[2]);
  for (let i = 1; i < waypoints.length; i++) {
    const a = waypoints[i - 1];
    const b = waypoints[i];
    const ex = b[0] - a[0];
    const ey = b[1] - a[1];
    const ez = b[2] - a[2];
    const len2 = ex * ex + ey * ey + ez * ez;
    let t = len2 > 0 ? ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey + (p[2] - a[2]) * ez) / len2 : 1;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    const d = Math.hypot(a[0] + t * ex - p[0], a[1] + t * ey - p[1], a[2] + t * ez - p[2]);
    if (d < bestD) {
      bestD = d;
      best = i;
    }
  }
  return best;
}
