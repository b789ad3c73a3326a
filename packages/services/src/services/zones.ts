import type { GeoArea, GeoPoint, NoFlyZone } from '@cam/protocol';
import { geodeticToEnu } from '@cam/sim';
import type { Obstacle, Shape } from '../geometry/obstacles';

// Geographic areas (lat/lon, as messages carry them) to shapes in the local ENU plane.

export function areaToShape(area: GeoArea, origin: GeoPoint): Shape {
  if (area.kind === 'circle') {
    const c = geodeticToEnu({ ...area.center, alt: origin.alt ?? 0 }, origin);
    return { kind: 'circle', center: [c[0], c[1]], radius: area.radius };
  }
  return {
    kind: 'polygon',
    points: area.points.map((p) => {
      const e = geodeticToEnu({ ...p, alt: origin.alt ?? 0 }, origin);
      return [e[0], e[1]] as [number, number];
    }),
  };
}

export function zoneToObstacle(zone: NoFlyZone, origin: GeoPoint): Obstacle {
  return { id: zone.id, shape: areaToShape(zone.area, origin), floor: zone.floor ?? 0, ceiling: zone.ceiling ?? 1_000 };
}
