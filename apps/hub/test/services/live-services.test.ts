import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { ConvoyPlan, NoFlyZone, SarOperation, TopicName, TopicPayload, Vec3 } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { LiveHost, areaToShape, sample, signedDistance, startServices, type RunningServices } from '@cam/services';
import type { RunningHub } from '../../src/server';
import { startCamHub } from '../cam/helpers';

// The convoy and SAR services against a real hub over real sockets, with the official-client-based CamClient.

const BUFFER = 150;
let hub: RunningHub;
let services: RunningServices;
let owner: LiveHost;
let ownerClient: CamClient;
let observer: CamClient;

/** Everything the observer received, and a bounded wait for a matching message. */
const seen: { topic: TopicName; value: unknown }[] = [];
const waiters = new Set<() => void>();
function waitFor<T extends TopicName>(topic: T, match: (v: TopicPayload<T>) => boolean, timeoutMs = 10_000): Promise<TopicPayload<T>> {
  return new Promise((resolve, reject) => {
    const check = () => {
      const hit = seen.find((m) => m.topic === topic && match(m.value as TopicPayload<T>));
      if (!hit) return false;
      waiters.delete(check as () => void);
      clearTimeout(timer);
      resolve(hit.value as TopicPayload<T>);
      return true;
    };
    const timer = setTimeout(() => {
      waiters.delete(check as () => void);
      reject(new Error(`no ${topic} matching within ${timeoutMs} ms`));
    }, timeoutMs);
    if (!check()) waiters.add(check as () => void);
  });
}

beforeAll(async () => {
  hub = await startCamHub();
  const url = `${hub.url}/hub`;
  services = await startServices({
    url,
    ownerId: 'test-services',
    convoy: { buffer: BUFFER, returnToNominal: true },
    sar: { swath: 40, overlap: 0.2, altitude: 60, altitudeStep: 10, speed: 12, units: [], spawn: { count: 2 }, zoneMargin: 0, floor: 0, ceiling: 1000, reportEvery: 1 },
    log: () => {},
  });
  observer = await CamClient.connect({ url, ownerId: 'test-operator', ownerKind: 'external' });
  for (const topic of ['NoFlyZone', 'SarOperation', 'ConvoyPlan', 'AgentAnnouncement', 'AgentCommand'] as const) {
    observer.on(topic, (value: unknown) => {
      seen.push({ topic, value });
      for (const w of [...waiters]) w();
    });
  }
  await observer.subscribe({ topics: ['NoFlyZone', 'SarOperation', 'ConvoyPlan', 'AgentAnnouncement', 'AgentCommand'] });
  // A third party owns three air taxis and forms a convoy of them by publishing its plan.
  ownerClient = await CamClient.connect({ url, ownerId: 'test-fleet', ownerKind: 'service' });
  owner = await LiveHost.start({ client: ownerClient, ownerId: 'test-fleet', warn: () => {} });
  const ids = ['taxi-a', 'taxi-b', 'taxi-c'];
  for (let i = 0; i < ids.length; i++) {
    await owner.spawn({ id: ids[i], type: 'vtol', position: [-3000 - 80 * i, 40 * (i - 1), 300], velocity: [40, 0, 0], mode: 'hold' }, `Taxi ${i}`);
  }
}, 30_000);

afterAll(async () => {
  await owner?.stop(true);
  await ownerClient?.close();
  await services?.close();
  await observer?.close();
  await hub?.close();
});

describe('services against a real hub', () => {
  it('SAR operation -> NoFlyZone, tasked units, and a rerouted convoy plan that avoids the zone; lifting it returns to nominal', async () => {
    const route: Vec3[] = [[-3000, 0, 300], [3000, 0, 300]];
    const plan: ConvoyPlan = {
      id: 'convoy-x',
      leaderId: 'taxi-a',
      members: ['taxi-a', 'taxi-b', 'taxi-c'],
      nominalRoute: route,
      route,
      revision: 0,
      params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30 },
      speed: 40,
      status: 'enroute',
    };
    await ownerClient.publishConvoyPlan(plan);
    for (const agentId of plan.members) await ownerClient.sendCommand({ agentId, command: { kind: 'convoy', convoyId: plan.id }, issuedBy: 'test-fleet' });

    const op: SarOperation = {
      id: 'sar-test',
      name: 'Test search',
      area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 250 },
      status: 'announced',
    };
    await observer.publishSarOperation(op);

    const zone: NoFlyZone = await waitFor('NoFlyZone', (z) => z.id === 'sar-test' && z.active);
    expect(zone.area).toEqual(op.area);
    const active = await waitFor('SarOperation', (o) => o.id === 'sar-test' && o.status === 'active');
    expect(active.units).toEqual(['sar-test-unit-1', 'sar-test-unit-2']);
    expect(active.issuedBy).toBe('test-services');
    for (const unit of active.units!) {
      const a = await waitFor('AgentAnnouncement', (x) => x.id === unit);
      expect(a.ownerId).toBe('test-services');
      const c = await waitFor('AgentCommand', (x) => x.agentId === unit && x.command.kind === 'waypoints');
      expect(c.command.kind === 'waypoints' && c.command.waypoints.length).toBeGreaterThan(4);
    }

    const rerouted = await waitFor('ConvoyPlan', (p) => p.id === 'convoy-x' && p.status === 'rerouted');
    expect(rerouted.revision).toBeGreaterThan(0);
    expect(rerouted.avoiding).toEqual(['sar-test']);
    expect(rerouted.nominalRoute).toEqual(route);
    const shape = areaToShape(zone.area, observer.world.origin);
    let clearance = Infinity;
    for (const p of sample(rerouted.route, 1)) clearance = Math.min(clearance, signedDistance([p[0], p[1]], shape));
    expect(clearance).toBeGreaterThanOrEqual(BUFFER - 1e-6);

    // Coverage progress arrives while the units search.
    await waitFor('SarOperation', (o) => o.id === 'sar-test' && o.status === 'active' && (o.coverage ?? 0) > 0, 15_000);

    // The operator ends the operation: the zone is lifted and the convoy returns to its nominal route.
    await observer.publishSarOperation({ ...active, status: 'ended', issuedBy: 'test-operator' });
    await waitFor('NoFlyZone', (z) => z.id === 'sar-test' && !z.active);
    const back = await waitFor('ConvoyPlan', (p) => p.id === 'convoy-x' && p.status === 'enroute' && p.revision > rerouted.revision);
    expect(back.avoiding).toEqual([]);
    for (const p of back.route) expect(Math.abs(p[1])).toBeLessThan(200);

    // A second operation tasks the same (now idle) units instead of spawning new ones.
    await observer.publishSarOperation({ ...op, id: 'sar-again', area: { kind: 'circle', center: { lat: 37.775, lon: -122.395 }, radius: 60 } });
    const again = await waitFor('SarOperation', (o) => o.id === 'sar-again' && o.status === 'active');
    expect(again.units).toEqual(active.units);
  }, 40_000);
});
