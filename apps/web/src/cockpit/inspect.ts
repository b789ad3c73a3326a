import type { Command, ConvoyPlan, GeoPoint, Vec3 } from '@cam/protocol';
import { enuToGeodetic } from '@cam/sim';
import type { AgentRecord, AgentStore } from '../store';

// What the inspector shows for one agent, computed from the store's record (the latest state
// received, or simulated for own agents) and the convoy plans. Pure: the panel and __cam.inspect()
// both read it, so a test compares exactly what a researcher sees.

export interface Inspection {
  id: string;
  name: string;
  type: string;
  ownerId: string;
  ownerKind: string;
  owned: boolean;
  mode: string;
  /** The active command: its kind and, for waypoints, the points (ENU metres). */
  command: { kind: Command['kind']; waypoints?: Vec3[]; convoyId?: string; altitude?: number } | undefined;
  /** ENU metres of the latest state. */
  position: Vec3;
  geodetic: { lat: number; lon: number; alt: number };
  velocity: Vec3;
  /** Ground speed and 3-D speed, m/s. */
  groundSpeed: number;
  speed: number;
  /** Degrees clockwise from north of the horizontal velocity (undefined below 0.2 m/s). */
  heading: number | undefined;
  /** Vertical speed, m/s (up positive). */
  climbRate: number;
  epoch: number;
  /** Seconds since the tab received (or simulated) this agent's latest state, to a frame; undefined until watched for a frame. */
  ageS: number | undefined;
  /** The owner's simulation time of the latest state, s. */
  stateT: number;
  convoy: { id: string; role: 'leader' | 'member'; status: string; sigma: number; neighbours: { id: string; distance: number }[] } | undefined;
}

export function headingDeg(v: readonly number[]): number | undefined {
  if (Math.hypot(v[0], v[1]) < 0.2) return undefined;
  const h = (Math.atan2(v[0], v[1]) * 180) / Math.PI; // east over north: clockwise from north
  return (h + 360) % 360;
}

function describeCommand(c: Command | undefined): Inspection['command'] {
  if (!c) return undefined;
  switch (c.kind) {
    case 'waypoints':
      return { kind: c.kind, waypoints: c.waypoints.map((p) => [p[0], p[1], p[2]] as Vec3) };
    case 'convoy':
      return { kind: c.kind, convoyId: c.convoyId };
    case 'takeoff':
      return { kind: c.kind, altitude: c.altitude };
    default:
      return { kind: c.kind };
  }
}

export function inspect(record: AgentRecord, store: AgentStore, convoys: Iterable<ConvoyPlan>, origin: GeoPoint, ageS: number | undefined): Inspection {
  const s = record.state;
  const p = s.position;
  const v = s.velocity;
  const g = enuToGeodetic([p[0], p[1], p[2]], origin);
  let convoy: Inspection['convoy'];
  for (const plan of convoys) {
    if (!plan.members.includes(record.id) || plan.status === 'disbanded') continue;
    const sigma = plan.params.sigma;
    const neighbours: { id: string; distance: number }[] = [];
    for (const m of plan.members) {
      if (m === record.id) continue;
      const other = store.get(m);
      if (!other) continue;
      const q = other.state.position;
      const d = Math.hypot(q[0] - p[0], q[1] - p[1], q[2] - p[2]);
      if (d <= sigma) neighbours.push({ id: m, distance: d });
    }
    neighbours.sort((a, b) => a.distance - b.distance);
    convoy = { id: plan.id, role: plan.leaderId === record.id ? 'leader' : 'member', status: plan.status, sigma, neighbours };
    break;
  }
  return {
    id: record.id,
    name: record.name,
    type: record.type,
    ownerId: record.ownerId,
    ownerKind: record.ownerKind,
    owned: record.owned,
    mode: record.mode,
    command: describeCommand(record.command),
    position: [p[0], p[1], p[2]],
    geodetic: { lat: g.lat, lon: g.lon, alt: g.alt ?? 0 },
    velocity: [v[0], v[1], v[2]],
    groundSpeed: Math.hypot(v[0], v[1]),
    speed: Math.hypot(v[0], v[1], v[2]),
    heading: headingDeg(v),
    climbRate: v[2],
    epoch: record.epoch,
    ageS,
    stateT: s.t,
    convoy,
  };
}
