import type { Vec3 } from '@cam/protocol';
import { Rng } from '@cam/sim';
import type { TrafficSpec } from '../scenario/schema';

// Extra agents in traffic: seeded start points and waypoint loops inside a disc around the centre.

export interface TrafficAgent {
  id: string;
  type: TrafficSpec['type'];
  position: Vec3;
  waypoints: Vec3[];
}

export function makeTraffic(spec: TrafficSpec, center: Vec3, seed: number): TrafficAgent[] {
  const rng = new Rng(seed ^ 0x5eed7aff);
  const [zMin, zMax] = spec.altitude;
  const point = (): Vec3 => {
    const a = rng.range(0, 2 * Math.PI);
    const d = spec.radius * Math.sqrt(rng.next());
    return [center[0] + d * Math.cos(a), center[1] + d * Math.sin(a), rng.range(zMin, zMax)];
  };
  const out: TrafficAgent[] = [];
  for (let i = 0; i < spec.count; i++) {
    const position = point();
    const waypoints = Array.from({ length: spec.waypoints }, point);
    out.push({ id: `traffic-${i + 1}`, type: spec.type, position, waypoints });
  }
  return out;
}
