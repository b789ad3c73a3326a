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
});
