import { afterAll, afterEach, beforeAll, describe, expect, it } from 'vitest';
import { HubConnectionBuilder, LogLevel } from '@microsoft/signalr';
import type { CamClient, CamStatus } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, nextEvent, startCamHub, state, TcpProxy, until, within } from './helpers';

// Subscriptions survive a lost connection: the client says Hello again, re-subscribes and gets a
// fresh snapshot; with stateful reconnect the same connection resumes with nothing lost.

describe('reconnect', () => {
  let hub: RunningHub;
  let proxy: TcpProxy;
  const clients: CamClient[] = [];

  beforeAll(async () => {
    hub = await startCamHub({ signalr: { disconnectGraceMs: 5_000 } });
  });
  afterEach(async () => {
    await Promise.all(clients.splice(0).map((c) => c.close()));
    await proxy?.close();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('re-subscribes after the socket is cut and fires the snapshot handlers again', async () => {
    proxy = await TcpProxy.start(hub.port);
    const owner = await connect(hub, 'tab-steady');
    const watcher = await connect(proxy, 'tab-flaky', 'tab', { statefulReconnect: false, retryDelaysMs: [50] });
    clients.push(owner, watcher);
    await owner.announce(announcement('steady-1', 'tab-steady'));
    const statuses: CamStatus[] = [];
    watcher.onStatus((s) => statuses.push(s));
    const snapshots: number[] = [];
    watcher.onSnapshot((s) => snapshots.push(s.agents.length));
    await watcher.subscribe({ topics: ['AgentAnnouncement', 'AgentState'] });
    const firstId = watcher.connectionId;

    // An agent appears while the watcher is away: the new snapshot has it.
    proxy.cut();
    await until(() => statuses.includes('reconnecting'), 5_000, 'reconnecting');
    await owner.announce(announcement('steady-2', 'tab-steady'));
    await until(() => snapshots.length === 2, 10_000, 'the second snapshot');
    expect(snapshots).toEqual([1, 2]);
    expect(statuses).toEqual(['reconnecting', 'connected']);
    expect(watcher.connectionId).not.toBe(firstId);

    const live = nextEvent(watcher, 'AgentState', (s) => s.id === 'steady-2' && s.seq === 1);
    owner.publishStates([state('steady-2', 1)]);
    expect((await live).id).toBe('steady-2');
  });

  it('an owner whose socket is cut loses its agents as owner-left, and may announce them again', async () => {
    proxy = await TcpProxy.start(hub.port);
    const watcher = await connect(hub, 'tab-watch-owner');
    const owner = await connect(proxy, 'tab-cut-owner', 'tab', { statefulReconnect: false, retryDelaysMs: [50] });
    clients.push(owner, watcher);
    await watcher.subscribe({ topics: ['AgentRemoved', 'AgentAnnouncement'] });
    await owner.announce(announcement('cut-1', 'tab-cut-owner'));
    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === 'cut-1');
    let back!: () => void;
    const reconnected = new Promise<void>((resolve) => (back = resolve));
    owner.onStatus((s) => s === 'connected' && back());
    proxy.cut();
    expect(await removed).toEqual({ id: 'cut-1', reason: 'owner-left' });
    await within(reconnected, 10_000, 'owner reconnected');
    const again = nextEvent(watcher, 'AgentAnnouncement', (a) => a.id === 'cut-1');
    expect(await owner.announce(announcement('cut-1', 'tab-cut-owner'))).toEqual({ epoch: 1 });
    await again;
  });

  it('with stateful reconnect the same connection resumes and no event is lost', async () => {
    proxy = await TcpProxy.start(hub.port);
    const svc = await connect(hub, 'svc-zones', 'service');
    const watcher = await connect(proxy, 'tab-stateful', 'tab', { retryDelaysMs: [50] });
    clients.push(svc, watcher);
    const snapshots: number[] = [];
    watcher.onSnapshot((s) => snapshots.push(s.zones.length));
    await watcher.subscribe({ topics: ['NoFlyZone'] });
    const id = watcher.connectionId;
    const zones: string[] = [];
    watcher.on('NoFlyZone', (z) => zones.push(z.id));
    proxy.cut();
    for (let i = 0; i < 5; i++) {
      await svc.publishNoFlyZone({
        id: `sz-${i}`,
        area: { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 100 + i },
        active: true,
      });
    }
    await until(() => zones.length === 5, 10_000, 'the five zones');
    expect(zones).toEqual(['sz-0', 'sz-1', 'sz-2', 'sz-3', 'sz-4']);
    expect(watcher.connectionId).toBe(id);
    expect(snapshots).toEqual([0]);
  });
});

describe('protocol version', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('turns away a connection whose URL asks for another protocol version, saying why', async () => {
    const connection = new HubConnectionBuilder()
      .withUrl(`${hub.url}/hub?v=7`)
      .configureLogging(LogLevel.None)
      .build();
    const closed = new Promise<Error | undefined>((resolve) => connection.onclose(resolve));
    // The Close may come while start() still waits for the handshake, or just after it.
    const startError = await connection.start().then(() => undefined, (e: Error) => e);
    const error = startError ?? (await within(closed, 5_000, 'the close'));
    expect(error?.message).toContain('CAM protocol version mismatch: this hub speaks version 1, the URL asked for v=7');
  });

  it('the client connects with its own version in the URL and Hello', async () => {
    const c = await connect(hub, 'tab-version');
    expect(c.status).toBe('connected');
    await c.close();
    expect(c.status).toBe('disconnected');
  });
});
