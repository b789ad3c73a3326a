import { randomBytes } from 'node:crypto';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { Vertiport, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';
import type { RunningHub } from '../../src/server';
import { announcement, connect, nextEvent, startCamHub } from './helpers';

// The vertiport topics through a real hub: Vertiport and VertiportSlot are relayed with the publisher's
// issuedBy; a slot request from a pilot names one of its own agents, else it is refused.

const vertiport: Vertiport = {
  id: 'vp-test',
  name: 'Test vertiport',
  position: { lat: 37.7763, lon: -122.3878, alt: 0 },
  pads: [{ id: 'vp-test-pad-1', position: [0, 0, 0], status: 'free' }],
  approachFix: [600, 0, 120],
  departureFix: [0, -600, 150],
  holding: { radius: 150, spacing: 30, levels: 4 },
  landingOccupancy: 90,
  departureOccupancy: 60,
  capacity: 48,
  status: 'open',
  queue: [],
  active: true,
  issuedBy: 'someone-else',
};

describe('vertiport topics', () => {
  let hub: RunningHub;
  const clients: CamClient[] = [];

  beforeAll(async () => {
    hub = await startCamHub({ auth: { secret: randomBytes(32), anonymousRoles: ['pilot'] } });
  });
  afterAll(async () => {
    await Promise.all(clients.map((c) => c.close()));
    await hub.close();
  });

  const service = async (ownerId: string) => {
    const token = await hub.mintToken(ownerId, ['service'], 600);
    const c = await connect(hub, ownerId, 'service', { accessToken: () => token });
    clients.push(c);
    return c;
  };
  const pilot = async (ownerId: string) => {
    const c = await connect(hub, ownerId, 'tab');
    clients.push(c);
    return c;
  };

  it('relays vertiports and slots with the publisher as issuedBy', async () => {
    const svc = await service('vp-service');
    const tab = await pilot('vp-watcher');
    await tab.subscribe({ topics: ['Vertiport', 'VertiportSlot'] });
    const got = nextEvent(tab, 'Vertiport', (v) => v.id === 'vp-test');
    await svc.call('PublishVertiport', vertiport);
    expect((await got).issuedBy).toBe('vp-service');

    const slot: VertiportSlot = {
      requestId: 'r1', agentId: 'taxi-1', vertiportId: 'vp-test', operation: 'landing', status: 'assigned', padId: 'vp-test-pad-1',
      start: 1_000_000, end: 1_090_000, eta: 990_000, delay: 10, revision: 0, frozen: false,
    };
    const gotSlot = nextEvent(tab, 'VertiportSlot', (s) => s.requestId === 'r1');
    await svc.call('PublishVertiportSlot', slot);
    expect(await gotSlot).toMatchObject({ padId: 'vp-test-pad-1', issuedBy: 'vp-service' });
  });

  it('a pilot may publish no vertiport', async () => {
    const tab = await pilot('vp-pilot-0');
    await expect(tab.call('PublishVertiport', vertiport)).rejects.toThrow('PublishVertiport: needs one of the roles operator, service (you have: pilot)');
  });

  it('relays a pilot\'s request for its own agent and refuses one for another\'s or an unknown agent', async () => {
    const svc = await service('vp-scheduler');
    await svc.subscribe({ topics: ['VertiportSlotRequest'] });
    const owner = await pilot('vp-pilot-1');
    const other = await pilot('vp-pilot-2');
    await owner.announce(announcement('vp-taxi-1', 'vp-pilot-1'));
    const request: VertiportSlotRequest = { requestId: 'vp-taxi-1-r1', agentId: 'vp-taxi-1', vertiportId: 'vp-test', operation: 'landing', eta: 2_000_000 };

    const got = nextEvent(svc, 'VertiportSlotRequest', (r) => r.requestId === 'vp-taxi-1-r1');
    await owner.call('RequestVertiportSlot', request);
    expect(await got).toMatchObject({ agentId: 'vp-taxi-1', issuedBy: 'vp-pilot-1' });

    await expect(other.call('RequestVertiportSlot', request)).rejects.toThrow("agentId: agent 'vp-taxi-1' is owned by 'vp-pilot-1'");
    await expect(owner.call('RequestVertiportSlot', { ...request, agentId: 'nobody' })).rejects.toThrow("VertiportSlotRequest: agentId: no agent 'nobody'");
    await expect(owner.call('RequestVertiportSlot', { ...request, operation: 'taxi' as 'landing' })).rejects.toThrow('VertiportSlotRequest: operation');
  });

  it('refuses relays past CAM_MAX_RELAYS_PER_SECOND on one connection; another connection still gets through', async () => {
    const limited = await startCamHub({ auth: { secret: randomBytes(32), anonymousRoles: ['pilot'] }, cam: { quotas: { relaysPerSecond: 50 } } });
    const opened: CamClient[] = [];
    try {
      const svc = async (ownerId: string) => {
        const token = await limited.mintToken(ownerId, ['service'], 600);
        const c = await connect(limited, ownerId, 'service', { accessToken: () => token });
        opened.push(c);
        return c;
      };
      const flooder = await svc('vp-flooder');
      const other = await svc('vp-other');
      const watcher = await connect(limited, 'vp-flood-watcher', 'tab');
      opened.push(watcher);
      await watcher.subscribe({ topics: ['Vertiport'] });
      let flooded = 0;
      watcher.on('Vertiport', (v) => {
        if (v.id.startsWith('vp-flood-')) flooded++;
      });
      // 400 at once: the bucket holds 100 (twice the rate) and refills at 50/s while they are handled.
      const results = await Promise.allSettled(Array.from({ length: 400 }, (_, i) => flooder.call('PublishVertiport', { ...vertiport, id: `vp-flood-${i}` })));
      const refused = results.filter((r): r is PromiseRejectedResult => r.status === 'rejected').map((r) => String(r.reason));
      const accepted = results.length - refused.length;
      expect(accepted).toBeGreaterThanOrEqual(100);
      expect(refused.length).toBeGreaterThan(200);
      expect(refused[0]).toContain(
        'PublishVertiport: quota: more than 50 relayed messages (advisories, vertiports, slots, slot requests) per second on this connection (limit CAM_MAX_RELAYS_PER_SECOND=50)',
      );
      const metrics = await (await fetch(`${limited.url}/metrics`)).text();
      const line = metrics.split('\n').find((l) => l.startsWith('cam_quota_refusals_total{limit="CAM_MAX_RELAYS_PER_SECOND"}'));
      expect(Number(line?.split(' ').pop())).toBe(refused.length);
      // Another connection's relay is judged on its own rate, and reaches the watcher after the accepted flood.
      const got = nextEvent(watcher, 'Vertiport', (v) => v.id === 'vp-not-flooded');
      await other.call('PublishVertiport', { ...vertiport, id: 'vp-not-flooded' });
      expect((await got).issuedBy).toBe('vp-other');
      expect(flooded).toBe(accepted);
    } finally {
      await Promise.all(opened.map((c) => c.close()));
      await limited.close();
    }
  });
});
