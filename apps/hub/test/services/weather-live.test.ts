import { spawn } from 'node:child_process';
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { NoFlyZone } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { DEFAULT_CONVOY_PARAMS, geodeticToEnu } from '@cam/sim';
import type { RunningHub } from '../../src/server';
import { pointInPolygon } from '@cam/services';
import { CLI_MAIN } from '@cam/services/processes';
import { startCamHub } from '../cam/helpers';

// The weather service as a separate process (`cam weather`) against a real hub: a convoy plan is known,
// a storm cell appears north of its route drifting south, and a subscriber sees the zone closed where the
// cell will be when the convoy gets there (across the route), not where the cell is.

const root = fileURLToPath(new URL('../../../../', import.meta.url));
const bin = CLI_MAIN;
const origin = { lat: 37.7786, lon: -122.3893, alt: 0 };

let hub: RunningHub;
beforeAll(async () => {
  hub = await startCamHub();
});
afterAll(async () => {
  await hub?.close();
});

describe('weather service live', () => {
  it('closes the airspace at the predicted encounter as a NoFlyZone through the hub', async () => {
    const dir = mkdtempSync(join(tmpdir(), 'cam-weather-'));
    const file = join(dir, 'storm.json');
    writeFileSync(file, JSON.stringify({
      name: 'storm', seed: 1, duration: 60, world: { origin },
      weather: { cells: [{ id: 'storm-1', center: [0, 800, 0], velocity: [0, -10], radius: 300, start: 1, lifetime: 300 }], margin: 40 },
    }));
    const observer = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: 'observer', ownerKind: 'external' });
    const route: [number, number, number][] = [[-3500, -2000, 300], [0, 0, 300], [3500, 2000, 300]];
    await observer.publishConvoyPlan({
      id: 'convoy-1', leaderId: 'taxi-1', members: ['taxi-1'], nominalRoute: route, route, revision: 0,
      params: { ...DEFAULT_CONVOY_PARAMS }, speed: 40, status: 'enroute',
    });
    const zone = new Promise<NoFlyZone>((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error('no hazard zone within 30 s')), 30_000);
      observer.on('NoFlyZone', (z) => {
        if (z.id !== 'hazard-storm-1') return;
        clearTimeout(timer);
        resolve(z);
      });
    });
    await observer.subscribe({ topics: ['NoFlyZone'] });
    const child = spawn(process.execPath, [bin, 'weather', '--hub', hub.url, '--scenario', file], { cwd: root, stdio: ['ignore', 'ignore', 'pipe'] });
    let stderr = '';
    child.stderr!.on('data', (d: Buffer) => (stderr += d.toString()));
    const exited = new Promise<number | null>((resolve) => child.once('exit', (code) => resolve(code)));
    try {
      const z = await zone.catch((e: Error) => {
        throw new Error(`${e.message}; stderr:\n${stderr}`);
      });
      expect(z).toMatchObject({ active: true, issuedBy: 'cam-weather', floor: 0, ceiling: 1000 });
      expect(z.reason).toMatch(/predicted encounter at t=/);
      expect(z.area.kind).toBe('polygon');
      if (z.area.kind !== 'polygon') return;
      const poly = z.area.points.map((p) => {
        const e = geodeticToEnu({ ...p, alt: 0 }, origin);
        return [e[0], e[1]] as [number, number];
      });
      // where the route crosses the cell's track: closed; where the cell is now: open
      expect(pointInPolygon([0, 0], poly)).toBe(true);
      expect(pointInPolygon([0, 800], poly)).toBe(false);
      // the moving cell itself, for viewers: where it is at a hub time, its drift, radius and end
      const cell = z.cell!;
      expect(cell).toMatchObject({ velocity: [0, -10, 0], radius: 300 });
      expect(Math.abs(cell.at - observer.hubNow())).toBeLessThan(30_000);
      expect(cell.until - cell.at).toBeGreaterThan(250_000);
      expect(cell.until - cell.at).toBeLessThanOrEqual(300_000);
      const c = geodeticToEnu({ ...cell.center, alt: 0 }, origin);
      // it appeared at (0, 800) 1 s after the service started and drifts south at 10 m/s
      expect(Math.abs(c[0])).toBeLessThan(1);
      expect(c[1]).toBeLessThanOrEqual(800.5);
      expect(c[1]).toBeGreaterThan(800 - 10 * 30);
    } finally {
      child.kill('SIGTERM');
      await observer.close();
    }
    expect(await exited).toBe(0);
  }, 60_000);
});
