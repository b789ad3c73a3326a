import { describe, expect, it } from 'vitest';
import { DEFAULT_ORIGIN, WGS84_A, WGS84_E2, enuToGeodetic, geodeticToEcef, geodeticToEnu } from '../src/geodesy';
import { Rng } from '../src/rng';

const DEG = Math.PI / 180;
const primeVertical = (latDeg: number): number => WGS84_A / Math.sqrt(1 - WGS84_E2 * Math.sin(latDeg * DEG) ** 2);

/** Meridian arc length between two latitudes, by Simpson integration of M(phi). */
function meridianArc(lat1: number, lat2: number): number {
  const m = (phiRad: number): number => (WGS84_A * (1 - WGS84_E2)) / (1 - WGS84_E2 * Math.sin(phiRad) ** 2) ** 1.5;
  const a = lat1 * DEG;
  const b = lat2 * DEG;
  const n = 2000;
  const h = (b - a) / n;
  let sum = m(a) + m(b);
  for (let i = 1; i < n; i++) sum += (i % 2 ? 4 : 2) * m(a + i * h);
  return (sum * h) / 3;
}

describe('geodesy (WGS84 <-> local ENU)', () => {
  it('maps the origin to zero and defaults to Oracle Park', () => {
    expect(DEFAULT_ORIGIN.lat).toBeCloseTo(37.7786, 6);
    expect(DEFAULT_ORIGIN.lon).toBeCloseTo(-122.3893, 6);
    const e = geodeticToEnu(DEFAULT_ORIGIN);
    for (const c of e) expect(Math.abs(c)).toBeLessThan(1e-6);
  });

  it('round-trips across a 20 km world to well under a millimetre', () => {
    const rng = new Rng(7);
    for (let i = 0; i < 500; i++) {
      const enu: [number, number, number] = [rng.range(-10_000, 10_000), rng.range(-10_000, 10_000), rng.range(-50, 3000)];
      const geo = enuToGeodetic(enu);
      const back = geodeticToEnu(geo);
      const err = Math.hypot(back[0] - enu[0], back[1] - enu[1], back[2] - enu[2]);
      expect(err).toBeLessThan(1e-4);
      const again = enuToGeodetic(back);
      expect(Math.abs(again.lat - geo.lat)).toBeLessThan(1e-10);
      expect(Math.abs(again.lon - geo.lon)).toBeLessThan(1e-10);
    }
  });

  it('gives the known distance along the meridian (10 km north and south)', () => {
    for (const dLat of [0.09, -0.09]) {
      const lat = DEFAULT_ORIGIN.lat + dLat;
      const enu = geodeticToEnu({ lat, lon: DEFAULT_ORIGIN.lon, alt: 0 });
      const arc = Math.abs(meridianArc(DEFAULT_ORIGIN.lat, lat));
      // The straight line is shorter than the arc by L^3 / (24 R^2), about 1 mm at 10 km.
      const chord = Math.hypot(...enu);
      expect(Math.abs(arc - chord)).toBeLessThan(0.1);
      expect(arc - chord).toBeGreaterThanOrEqual(0);
      expect(Math.abs(enu[0])).toBeLessThan(1e-6); // due north: no east component
      expect(Math.sign(enu[1])).toBe(Math.sign(dLat));
      // The Earth curves away: a point on the ellipsoid 10 km off lies ~7.8 m below the tangent plane.
      expect(enu[2]).toBeLessThan(-7);
      expect(enu[2]).toBeGreaterThan(-9);
    }
  });

  it('gives the known distance along the parallel (10 km east and west)', () => {
    const lat = DEFAULT_ORIGIN.lat;
    const r = primeVertical(lat) * Math.cos(lat * DEG); // radius of the circle of latitude
    for (const dLon of [0.1136, -0.1136]) {
      const enu = geodeticToEnu({ lat, lon: DEFAULT_ORIGIN.lon + dLon, alt: 0 });
      const chord = 2 * r * Math.sin(Math.abs(dLon * DEG) / 2);
      const arc = r * Math.abs(dLon * DEG);
      expect(arc).toBeGreaterThan(9_900);
      expect(Math.abs(Math.hypot(...enu) - chord)).toBeLessThan(0.1);
      expect(Math.sign(enu[0])).toBe(Math.sign(dLon));
    }
  });

  it('matches the ECEF straight-line distance between two far points', () => {
    const a = { lat: 37.70, lon: -122.47, alt: 10 };
    const b = { lat: 37.86, lon: -122.30, alt: 400 };
    const ea = geodeticToEnu(a);
    const eb = geodeticToEnu(b);
    const ca = geodeticToEcef(a);
    const cb = geodeticToEcef(b);
    const dEnu = Math.hypot(eb[0] - ea[0], eb[1] - ea[1], eb[2] - ea[2]);
    const dEcef = Math.hypot(cb[0] - ca[0], cb[1] - ca[1], cb[2] - ca[2]);
    expect(dEcef).toBeGreaterThan(20_000);
    expect(Math.abs(dEnu - dEcef)).toBeLessThan(1e-6);
  });

  it('uses altitude as metres above the ellipsoid, up at the origin', () => {
    const enu = geodeticToEnu({ ...DEFAULT_ORIGIN, alt: 123.25 });
    expect(enu[2]).toBeCloseTo(123.25, 6);
    expect(enuToGeodetic([0, 0, 500]).alt).toBeCloseTo(500, 6);
  });
});
