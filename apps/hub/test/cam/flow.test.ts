import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, collect, connect, nextEvent, startCamHub, state, until } from './helpers';

// The main flow: Hello, Subscribe with snapshot, Announce, PublishStates, SendCommand, world topics.

describe.each(['json', 'messagepack'] as const)('CAM hub flow over %s', (protocol) => {
  let hub: RunningHub;
  const clients: CamClient[] = [];
  const open = async (ownerId: string, kind: Parameters<typeof connect>[2] = 'tab') => {
    const c = await connect(hub, ownerId, kind, { protocol });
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

  it('says hello with the world and a connection id, and estimates the hub clock', async () => {
    const tab = await open('tab-hello');
    expect(tab.connectionId).toMatch(/.+/);
    expect(tab.world.origin.lat).toBeCloseTo(37.7786, 4);
    // Same process, same clock: a sanity bound (a unit or offset error shows hours), not a latency figure.
    expect(Math.abs(tab.hubNow() - Date.now())).toBeLessThan(1_000);
    const t = await tab.hubTime();
    expect(Math.abs(t - Date.now())).toBeLessThan(1_000);
  });

  it('announces, streams states to subscribers and delivers commands to the owner', async () => {
    const owner = await open(`tab-owner-${protocol}`);
    const watcher = await open(`tab-watch-${protocol}`);
    const service = await open(`svc-${protocol}`, 'service');
    const snap = await watcher.subscribe({ topics: ['AgentAnnouncement', 'AgentState', 'AgentRemoved'] });
    expect(snap.world.name).toBeTruthy();

    const id = `agent-${protocol}-1`;
    const announced = nextEvent(watcher, 'AgentAnnouncement', (a) => a.id === id);
    const { epoch } = await owner.announce(announcement(id, `tab-owner-${protocol}`));
    expect(epoch).toBe(1);
    const a = await announced;
    expect(a.epoch).toBe(1);
    expect(a.ownerId).toBe(`tab-owner-${protocol}`);

    const seen = nextEvent(watcher, 'AgentState', (s) => s.id === id && s.seq === 3);
    owner.publishStates([state(id, 1), state(id, 2), state(id, 3)]);
    const s = await seen;
    expect(s.position).toEqual([3, 0, 50]);
    expect('epoch' in s).toBe(false);

    const command = nextEvent(owner, 'AgentCommand', (c) => c.agentId === id);
    await service.sendCommand({ agentId: id, issuedBy: `svc-${protocol}`, command: { kind: 'waypoints', waypoints: [[100, 200, 60]] } });
    const got = await command;
    expect(got.command).toEqual({ kind: 'waypoints', waypoints: [[100, 200, 60]] });

    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === id);
    await owner.removeAgent({ id, reason: 'removed' });
    expect(await removed).toEqual({ id, reason: 'removed', by: `tab-owner-${protocol}` });
    const after = await watcher.getSnapshot();
    expect(after.agents.find((x) => x.announcement.id === id)).toBeUndefined();
  });

  it('delivers batched states as AgentStateBatch to subscribers that ask for it', async () => {
    const owner = await open(`tab-batch-${protocol}`);
    const watcher = await open(`tab-batchwatch-${protocol}`);
    await watcher.subscribe({ topics: ['AgentState'], batched: true });
    const singles = collect(watcher, 'AgentState');
    const ids = [0, 1, 2, 3, 4].map((i) => `b-${protocol}-${i}`);
    for (const id of ids) await owner.announce(announcement(id, `tab-batch-${protocol}`));
    const batch = nextEvent(watcher, 'AgentStateBatch', (b) => b.states.length === ids.length);
    owner.publishStates(ids.map((id) => state(id, 7)));
    const b = await batch;
    expect(b.states.map((x) => x.id)).toEqual(ids);
    expect(b.states.every((x) => x.seq === 7)).toBe(true);
    expect(singles).toEqual([]);
  });

  it('narrows agent topics to the agents asked for', async () => {
    const owner = await open(`tab-narrow-${protocol}`);
    const watcher = await open(`tab-narrowwatch-${protocol}`);
    const [x, y] = [`n-${protocol}-x`, `n-${protocol}-y`];
    await owner.announce(announcement(x, `tab-narrow-${protocol}`));
    await owner.announce(announcement(y, `tab-narrow-${protocol}`));
    const snap = await watcher.subscribe({ topics: ['AgentState'], agentIds: [y] });
    expect(snap.agents.map((g) => g.announcement.id)).toEqual([y]);
    const got = collect(watcher, 'AgentState');
    owner.publishStates([state(x, 1), state(y, 1)]);
    await until(() => got.length > 0, 5_000, 'a state of y');
    owner.publishStates([state(x, 2), state(y, 2)]);
    await until(() => got.some((s) => s.seq === 2), 5_000, 'the second state of y');
    expect(got.every((s) => s.id === y)).toBe(true);
  });

  it('stores and fans out zones, operations and convoy plans; lifted ones leave the snapshot', async () => {
    const svc = await open(`svc-world-${protocol}`, 'service');
    const tab = await open(`tab-world-${protocol}`);
    await tab.subscribe({ topics: ['NoFlyZone', 'SarOperation', 'ConvoyPlan'] });
    const zoneId = `zone-${protocol}`;
    const zone = nextEvent(tab, 'NoFlyZone', (z) => z.id === zoneId);
    await svc.publishNoFlyZone({
      id: zoneId,
      area: { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 300 },
      floor: 0,
      ceiling: 400,
      active: true,
    });
    expect((await zone).ceiling).toBe(400);
    const op = nextEvent(tab, 'SarOperation', (o) => o.id === `sar-${protocol}`);
    await svc.publishSarOperation({
      id: `sar-${protocol}`,
      name: 'Pier 39 search',
      area: { kind: 'circle', center: { lat: 37.8087, lon: -122.4098 }, radius: 500 },
      status: 'active',
    });
    await op;
    const plan = nextEvent(tab, 'ConvoyPlan', (p) => p.id === `convoy-${protocol}`);
    await svc.publishConvoyPlan({
      id: `convoy-${protocol}`,
      leaderId: 'v1',
      members: ['v1', 'v2'],
      nominalRoute: [[0, 0, 100], [1000, 0, 100]],
      route: [[0, 0, 100], [1000, 0, 100]],
      revision: 0,
      params: { beta: 1, sigma: 200, spacing: 50, minSeparation: 20 },
      speed: 20,
      status: 'forming',
    });
    await plan;
    let snap = await tab.getSnapshot();
    expect(snap.zones.map((z) => z.id)).toContain(zoneId);
    expect(snap.operations.map((o) => o.id)).toContain(`sar-${protocol}`);
    expect(snap.convoys.map((c) => c.id)).toContain(`convoy-${protocol}`);

    const lifted = nextEvent(tab, 'NoFlyZone', (z) => z.id === zoneId && !z.active);
    await svc.publishNoFlyZone({
      id: zoneId,
      area: { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 300 },
      floor: 0,
      ceiling: 400,
      active: false,
    });
    await lifted;
    snap = await tab.getSnapshot();
    expect(snap.zones.map((z) => z.id)).not.toContain(zoneId);
  });

  it('delivers commands reliably and in order while states stream (events are never coalesced)', async () => {
    const owner = await open(`tab-order-${protocol}`);
    const svc = await open(`svc-order-${protocol}`, 'service');
    const id = `order-${protocol}`;
    await owner.announce(announcement(id, `tab-order-${protocol}`));
    const altitudes: number[] = [];
    owner.on('AgentCommand', (c) => c.command.kind === 'takeoff' && altitudes.push(c.command.altitude));
    let seq = 1;
    const timer = setInterval(() => owner.publishStates([state(id, seq++)]), 1);
    try {
      await Promise.all(
        Array.from({ length: 100 }, (_, i) =>
          svc.sendCommand({ agentId: id, issuedBy: `svc-order-${protocol}`, command: { kind: 'takeoff', altitude: i + 1 } }),
        ),
      );
      await until(() => altitudes.length === 100, 5_000, 'all 100 commands');
    } finally {
      clearInterval(timer);
    }
    expect(altitudes).toEqual(Array.from({ length: 100 }, (_, i) => i + 1));
    const snap = await owner.getSnapshot();
    expect(snap.agents.find((a) => a.announcement.id === id)?.command).toEqual({ kind: 'takeoff', altitude: 100 });
  });

  it('removes the agents of an owner that leaves, with reason owner-left', async () => {
    const owner = await open(`tab-leaving-${protocol}`);
    const watcher = await open(`tab-stays-${protocol}`);
    await watcher.subscribe({ topics: ['AgentRemoved'] });
    const id = `leaving-${protocol}`;
    await owner.announce(announcement(id, `tab-leaving-${protocol}`));
    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === id);
    await owner.close();
    expect(await removed).toEqual({ id, reason: 'owner-left' });
  });
});

describe.each(['ServerSentEvents', 'LongPolling'] as const)('CAM hub over %s', (transport) => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('says hello, subscribes with a snapshot, and gets states and commands', async () => {
    const owner = await connect(hub, `tab-${transport}`, 'tab', { transport });
    const watcher = await connect(hub, `watch-${transport}`, 'tab', { transport });
    try {
      await owner.announce(announcement(`t-${transport}`, `tab-${transport}`));
      const snap = await watcher.subscribe({ topics: ['AgentState'] });
      expect(snap.agents.map((a) => a.announcement.id)).toEqual([`t-${transport}`]);
      const seen = nextEvent(watcher, 'AgentState', (s) => s.seq === 2);
      owner.publishStates([state(`t-${transport}`, 2)]);
      expect((await seen).id).toBe(`t-${transport}`);
      const command = nextEvent(owner, 'AgentCommand');
      await watcher.sendCommand({ agentId: `t-${transport}`, issuedBy: `watch-${transport}`, command: { kind: 'land' } });
      expect((await command).command).toEqual({ kind: 'land' });
    } finally {
      await Promise.all([owner.close(), watcher.close()]);
    }
  });
});
