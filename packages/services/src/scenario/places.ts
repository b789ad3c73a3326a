import type { GeoPoint, Vec3 } from '@cam/protocol';
import { geodeticToEnu } from '@cam/sim';
import type { Place } from './schema';

/** A scenario place (ENU triple or geographic point) in local ENU metres. Geographic altitude is height above the origin. */
export function toEnu(place: Place, origin: GeoPoint): Vec3 {
  if (Array.isArray(place)) return [place[0], place[1], place[2]];
  const p = place as GeoPoint;
  const e = geodeticToEnu({ lat: p.lat, lon: p.lon, alt: origin.alt ?? 0 }, origin);
  return [e[0], e[1], p.alt ?? 0];
}
