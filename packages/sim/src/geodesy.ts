import type { GeoPoint, Vec3 } from '@cam/protocol';
import { DEFAULT_WORLD } from '@cam/protocol';

// WGS84 geodetic <-> local ENU through Earth-centred, Earth-fixed (ECEF) coordinates. Exact
// transformations (no flat-Earth approximation), so errors stay at the floating-point level across
// a 20 km world and beyond.

/** WGS84 semi-major axis, metres. */
export const WGS84_A = 6_378_137;
/** WGS84 flattening. */
export const WGS84_F = 1 / 298.257223563;
/** First eccentricity squared. */
export const WGS84_E2 = WGS84_F * (2 - WGS84_F);
const B = WGS84_A * (1 - WGS84_F);
const EP2 = (WGS84_A * WGS84_A - B * B) / (B * B);

const DEG = Math.PI / 180;

/** The default origin of the local frame: Oracle Park, San Francisco. */
export const DEFAULT_ORIGIN: GeoPoint = DEFAULT_WORLD.origin;

/** Geodetic (degrees, metres above the ellipsoid) to ECEF metres. */
export function geodeticToEcef(point: GeoPoint): Vec3 {
  const lat = point.lat * DEG;
  const lon = point.lon * DEG;
  const alt = point.alt ?? 0;
  const sinLat = Math.sin(lat);
  const cosLat = Math.cos(lat);
  const n = WGS84_A / Math.sqrt(1 - WGS84_E2 * sinLat * sinLat);
  return [
    (n + alt) * cosLat * Math.cos(lon),
    (n + alt) * cosLat * Math.sin(lon),
    (n * (1 - WGS84_E2) + alt) * sinLat,
  ];
}

/** ECEF metres to geodetic. Bowring's start, refined by Newton-style iteration to sub-millimetre. */
export function ecefToGeodetic(ecef: Vec3): GeoPoint {
  const [x, y, z] = ecef;
  const p = Math.hypot(x, y);
  const lon = Math.atan2(y, x);
  // Bowring's parametric-latitude formula: already accurate to ~1e-9 rad near the surface.
  const theta = Math.atan2(z * WGS84_A, p * B);
  let lat = Math.atan2(z + EP2 * B * Math.sin(theta) ** 3, p - WGS84_E2 * WGS84_A * Math.cos(theta) ** 3);
  let alt = 0;
  for (let i = 0; i < 3; i++) {
    const sinLat = Math.sin(lat);
    const n = WGS84_A / Math.sqrt(1 - WGS84_E2 * sinLat * sinLat);
    alt = Math.abs(Math.cos(lat)) > 1e-12 ? p / Math.cos(lat) - n : Math.abs(z) - n * (1 - WGS84_E2);
    lat = Math.atan2(z, p * (1 - (WGS84_E2 * n) / (n + alt)));
  }
  return { lat: lat / DEG, lon: lon / DEG, alt };
}

/** A WGS84 point to local ENU metres [east, north, up] around `origin`. */
export function geodeticToEnu(point: GeoPoint, origin: GeoPoint = DEFAULT_ORIGIN): Vec3 {
  const o = geodeticToEcef(origin);
  const q = geodeticToEcef(point);
  const dx = q[0] - o[0];
  const dy = q[1] - o[1];
  const dz = q[2] - o[2];
  const lat = origin.lat * DEG;
  const lon = origin.lon * DEG;
  const sLat = Math.sin(lat);
  const cLat = Math.cos(lat);
  const sLon = Math.sin(lon);
  const cLon = Math.cos(lon);
  return [
    -sLon * dx + cLon * dy,
    -sLat * cLon * dx - sLat * sLon * dy + cLat * dz,
    cLat * cLon * dx + cLat * sLon * dy + sLat * dz,
  ];
}

/** Local ENU metres around `origin` back to a WGS84 point. */
export function enuToGeodetic(vec: Vec3, origin: GeoPoint = DEFAULT_ORIGIN): GeoPoint {
  const [e, n, u] = vec;
  const o = geodeticToEcef(origin);
  const lat = origin.lat * DEG;
  const lon = origin.lon * DEG;
  const sLat = Math.sin(lat);
  const cLat = Math.cos(lat);
  const sLon = Math.sin(lon);
  const cLon = Math.cos(lon);
  return ecefToGeodetic([
    o[0] - sLon * e - sLat * cLon * n + cLat * cLon * u,
    o[1] + cLon * e - sLat * sLon * n + cLat * sLon * u,
    o[2] + cLat * n + sLat * u,
  ]);
}
