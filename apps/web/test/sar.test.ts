import { describe, expect, it } from 'vitest';
import { DEFAULT_WORLD } from '@cam/protocol';
import { geodeticToEnu } from '@cam/sim';
import { buildAnnouncement } from '../src/sar';

const origin = DEFAULT_WORLD.origin;
const NOW = 1_765_000_000_000;

describe('SAR announcement from the operator panel', () => {
  it('places an ENU centre on Earth so that it maps back to the same metres', () => {
    const op = buildAnnouncement({ position: [-2300, -1300], radius: 150, minutes: 10 }, origin, NOW, 'tab-0123abcd');
    expect(op.status).toBe('announced');
    expect(op.area.kind).toBe('circle');
    if (op.area.kind !== 'circle') return;
    const back = geodeticToEnu({ ...op.area.center, alt: 0 }, origin);
    expect(back[0]).toBeCloseTo(-2300, 3);
    expect(back[1]).toBeCloseTo(-1300, 3);
    expect(op.area.radius).toBe(150);
    expect(op.start).toBe(NOW);
    expect(op.end).toBe(NOW + 10 * 60_000);
    expect(op.issuedBy).toBe('tab-0123abcd');
    expect(op.id).toBe(`sar-0123abcd-${NOW.toString(36)}`);
  });

  it('takes a geodetic centre as given and keeps a given name and id', () => {
    const op = buildAnnouncement({ center: { lat: 37.7786, lon: -122.3893 }, radius: 250, minutes: 0.5, name: ' Ballpark ', id: 'sar-x' }, origin, NOW, 'tab-1');
    expect(op.area).toEqual({ kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 250 });
    expect(op.name).toBe('Ballpark');
    expect(op.id).toBe('sar-x');
    expect(op.end! - op.start!).toBe(30_000);
  });

  it('refuses bad input with the field and the limit', () => {
    const base = { position: [0, 0] as [number, number], radius: 100, minutes: 5 };
    expect(() => buildAnnouncement({ ...base, radius: 0 }, origin, NOW, 'tab-1')).toThrow('announceSar: radius: must be metres from 1 to 50000, got 0');
    expect(() => buildAnnouncement({ ...base, radius: Number.NaN }, origin, NOW, 'tab-1')).toThrow('radius');
    expect(() => buildAnnouncement({ ...base, minutes: 2000 }, origin, NOW, 'tab-1')).toThrow('announceSar: minutes: must be minutes from 0.1 to 1440, got 2000');
    expect(() => buildAnnouncement({ radius: 100, minutes: 5 }, origin, NOW, 'tab-1')).toThrow('announceSar: position: must be [east, north]');
    expect(() => buildAnnouncement({ ...base, center: { lat: 37, lon: -122 } }, origin, NOW, 'tab-1')).toThrow('either center');
    expect(() => buildAnnouncement({ center: { lat: 95, lon: 0 }, radius: 100, minutes: 5 }, origin, NOW, 'tab-1')).toThrow('center.lat');
    expect(() => buildAnnouncement({ ...base, name: 'x'.repeat(200) }, origin, NOW, 'tab-1')).toThrow('name');
  });
});
