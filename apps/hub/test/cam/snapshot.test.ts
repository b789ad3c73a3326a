import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, nextEvent, startCamHub, state, until, within } from './helpers';

// A client that joins late sees the whole world at once, before the live stream.

describe('late join', () => {
  let hub: RunningHub;
  const clients: CamClient[] = [];
  const open = async (ownerId: string, kind: Parameters<typeof connect>[2] = 'tab') => {
    const c = await connect(hub, ownerId, kind);
    clients.push(c);
    return c;
  };

  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await Promise.all(clients.map((c) => c.close()));
    await hub.close();
  });

  it('gets every live agent with its last state, active command and epoch, and the zones, convoys and operations', async () => {
    const owner = await open('tab-early');
    const svc = await open('svc-early', 'service');
    for (const id of ['e1', 'e2', 'e3']) await owner.announce(announcement(id, 'tab-early'));
    owner.publishStates([state('e1', 4, [1, 2, 3]), state('e2', 9, [4, 5, 6])]);
    await svc.sendCommand({ agentId: 'e3', issuedBy: 'svc-early', command: { kind: 'takeoff', altitude: 120 } });
    await svc.publishNoFlyZone({
      id: 'z-early',
      area: { kind: 'polygon', points: [{ lat: 37.77, lon: -122.39 }, { lat: 37.78, lon: -122.39 }, { lat: 37.78, lon: -122.38 }] },
      active: true,
    });
    await svc.publishSarOperation({
      id: 'sar-early',
      name: 'Bay search',
      area: { kind: 'circle', center: { lat: 37.8, lon: -122.4 }, radius: 800 },
      status: 'announced',
    });

    const late = await open('tab-late');
    const snap = await late.subscribe({ topics: ['AgentAnnouncement', 'AgentState', 'AgentRemoved', 'NoFlyZone', 'SarOperation', 'ConvoyPlan'] });
    const byId = new Map(snap.agents.map((a) => [a.announcement.id, a]));
    expect([...byId.keys()].sort()).toEqual(['e1', 'e2', 'e3']);
    expect(byId.get('e1')!.state).toMatchObject({ seq: 4, position: [1, 2, 3] });
    expect(byId.get('e2')!.state).toMatchObject({ seq: 9, position: [4, 5, 6] });
    expect(byId.get('e3')!.command).toEqual({ kind: 'takeoff', altitude: 120 });
    expect(byId.get('e1')!.epoch).toBe(1);
    expect(byId.get('e1')!.announcement).toMatchObject({ ownerId: 'tab-early', ownerKind: 'tab', epoch: 1 });
    // Defaults filled in by the schema are part of the stored zone.
    expect(snap.zones).toEqual([expect.objectContaining({ id: 'z-early', floor: 0, ceiling: 1000 })]);
    expect(snap.operations.map((o) => o.id)).toEqual(['sar-early']);
    expect(snap.convoys).toEqual([]);
    expect(Math.abs(snap.hubTime - Date.now())).toBeLessThan(1_000);
    expect(late.lastSnapshot).toBe(snap);
  });

  it('delivers the snapshot before any live message, even while states stream', async () => {
    const owner = await open('tab-streaming');
    await owner.announce(announcement('busy', 'tab-streaming'));
    let seq = 1;
    const timer = setInterval(() => owner.publishStates([state('busy', seq++)]), 1);
    try {
      const late = await open('tab-late-2');
      const log: string[] = [];
      late.onSnapshot(() => log.push('snapshot'));
      late.on('AgentState', (s) => log.push(`state ${s.seq}`));
      const snap = await late.subscribe({ topics: ['AgentState'] });
      log.push('subscribe returned');
      await until(() => log.length >= 5, 5_000, 'live states after the snapshot');
      expect(log[0]).toBe('snapshot');
      expect(log[1]).toBe('subscribe returned');
      const snapSeq = snap.agents.find((a) => a.announcement.id === 'busy')!.state.seq;
      const liveSeqs = log.slice(2).map((l) => Number(l.split(' ')[1]));
      // Live states held back during the subscribe may be older than the snapshot; afterwards they grow.
      expect(liveSeqs[liveSeqs.length - 1]).toBeGreaterThan(snapSeq);
    } finally {
      clearInterval(timer);
    }
  });

  it('GetSnapshot returns the same world on demand', async () => {
    const c = await open('tab-get');
    const other = await open('tab-get-other');
    const announced = nextEvent(c, 'AgentAnnouncement', () => true, 300).catch(() => 'none');
    await other.announce(announcement('get-1', 'tab-get-other'));
    const snap = await within(c.getSnapshot(), 5_000, 'snapshot');
    expect(snap.agents.map((a) => a.announcement.id)).toContain('get-1');
    // Not subscribed: nothing live arrives.
    expect(await announced).toBe('none');
  });
});
