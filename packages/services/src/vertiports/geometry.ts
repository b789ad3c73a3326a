import type { GeoPoint, Vec3, VertiportSite } from '@cam/protocol';
import { geodeticToEnu } from '@cam/sim';

// Where a vertiport's pads, fixes, holding circles and stands are in a world's local ENU frame. A site
// names its reference point on Earth and gives everything else as offsets from it (metres east, north, up).

export interface SiteFrame {
  /** The reference point in world ENU (up = the deck's height above the origin). */
  center: Vec3;
  pads: Map<string, Vec3>;
  approachFix: Vec3;
  departureFix: Vec3;
}

export function siteFrame(site: VertiportSite, origin: GeoPoint): SiteFrame {
  const e = geodeticToEnu({ lat: site.position.lat, lon: site.position.lon, alt: origin.alt ?? 0 }, origin);
  const center: Vec3 = [e[0], e[1], site.position.alt ?? 0];
  const at = (o: Vec3): Vec3 => [center[0] + o[0], center[1] + o[1], center[2] + o[2]];
  return {
    center,
    pads: new Map(site.pads.map((p) => [p.id, at(p.position)])),
    approachFix: at(site.approachFix),
    departureFix: at(site.departureFix),
  };
}

/** Eight waypoints of the circular hold around the approach fix at a level (flown as a loop, counter-clockwise). */
export function holdingCircle(frame: SiteFrame, site: VertiportSite, level: number): Vec3[] {
  const [x, y, z] = frame.approachFix;
  const up = z + Math.min(level, site.holding.levels - 1) * site.holding.spacing;
  return Array.from({ length: 8 }, (_, i) => {
    const a = (i / 8) * 2 * Math.PI;
    return [x + site.holding.radius * Math.cos(a), y + site.holding.radius * Math.sin(a), up] as Vec3;
  });
}

/**
 * Parking stand k of a vertiport: rows of five, 30 m apart, starting `offset` m north of the reference point, so
 * that no stand and no path between a stand and a pad crosses another pad.
 */
export function standPosition(frame: SiteFrame, k: number, offset = 80): Vec3 {
  const [x, y, z] = frame.center;
  return [x + ((k % 5) - 2) * 30, y + offset + Math.floor(k / 5) * 30, z];
}

export const horizontal = (a: Vec3, b: Vec3): number => Math.hypot(a[0] - b[0], a[1] - b[1]);
export const distance = (a: Vec3, b: Vec3): number => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
