import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CamClient } from '@cam/client';
import { parseScenario, runLive } from '@cam/services';
import type { RunningHub } from '../../src/server';
import { startCamHub } from '../cam/helpers';

// `cam run --hub`: a short scenario live against a real hub, in real time, services as their own client.

let hub: RunningHub;
beforeAll(async () => {
  hub = await startCamHub();
});
afterAll(async () => {
  await hub?.close();
});

const scenario = parseScenario(
  JSON.stringify({
    name: 'live short',
    seed: 3,
    duration: 8,
    world: { origin: { lat: 37.7786, lon: -122.3893 } },
    agents: [
      { id: 'lt-1', type: 'vtol', position: [-2500, 0, 300], velocity: [40, 0, 0], mode: 'hold' },
      { id: 'lt-2', type: 'vtol', position: [-2580, -40, 300], velocity: [40, 0, 0], mode: 'hold' },
      { id: 'lt-3', type: 'vtol', position: [-2580, 40, 300], velocity: [40, 0, 0], mode: 'hold' },
      { id: 'lq-1', type: 'quadrotor', position: [0, -150, 50], mode: 'hold' },
      { id: 'lq-2', type: 'quadrotor', position: [40, -150, 60], mode: 'hold' },
    ],
    convoys: [{ id: 'live-convoy', leader: 'lt-1', members: ['lt-1', 'lt-2', 'lt-3'], route: [[-2500, 0, 300], [2500, 0, 300]], speed: 40 }],
    services: { sar: { units: ['lq-1', 'lq-2'], reportEvery: 1 } },
    events: [{ at: 1, sar: { id: 'live-sar', center: { lat: 37.7786, lon: -122.3893 }, radius: 200, minutes: 5 } }],
  }),
  'live-short.json',
);

describe('live scenario run against a real hub', () => {
  it('owns the agents, runs the services through the hub, and reports the reroute and the zone', async () => {
    const { report, wallSeconds } = await runLive(scenario, { url: `${hub.url}/hub`, log: () => {} });
    expect(wallSeconds).toBeGreaterThanOrEqual(8);
    const convoy = report.convoys[0];
    expect(convoy.route.replans.map((p) => p.status)).toContain('rerouted');
    expect(convoy.route.replans.find((p) => p.status === 'rerouted')!.avoiding).toEqual(['live-sar']);
    expect(report.zones).toHaveLength(1);
    expect(report.zones[0].exempt).toEqual(['lq-1', 'lq-2']);
    expect(report.intrusions.count).toBe(0);
    expect(report.sar[0].units).toEqual(['lq-1', 'lq-2']);
    expect(report.sar[0].coverage).toBeGreaterThan(0);
    expect(report.separation.samples).toBeGreaterThan(30);
    // The agents left the world at the end (no --keep).
    const probe = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: 'probe', ownerKind: 'external' });
    const world = await probe.getSnapshot();
    await probe.close();
    expect(world.agents.map((a) => a.announcement.id).filter((id) => id.startsWith('lt-') || id.startsWith('lq-'))).toEqual([]);
    expect(world.convoys.find((c) => c.id === 'live-convoy')?.status).toBe('rerouted');
  }, 30_000);
});
