import { randomBytes } from 'node:crypto';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CamClient } from '@cam/client';
import type { NoFlyZone, OwnerKind, Role, SarOperation } from '@cam/protocol';
import { startHub, type RunningHub } from '../../src/server';
import { announcement, hubUrl, nextEvent, state, until } from '../cam/helpers';

// The attacks of the trust issue, each against a real hub over real sockets with the official
// client: anonymous connections hold the role `pilot` only (as on a hub that listens beyond
// loopback); the worker, the service and the operator hold tokens minted with the hub's key. Each
// attack is refused with an error that says why, takes nothing, and leaves a bystander unaffected.

let hub: RunningHub;
let watcher: CamClient;
let worker: CamClient;
let service: CamClient;
const clients: CamClient[] = [];

async function client(ownerId: string, ownerKind: OwnerKind = 'tab', extra: { roles?: Role[]; ownerToken?: string; capacity?: number } = {}): Promise<CamClient> {
  const token = extra.roles ? await hub.mintToken(`${ownerId}-principal`, extra.roles, 600) : undefined;
  const c = await CamClient.connect({
    url: hubUrl(hub),
    ownerId,
    ownerKind,
    logLevel: 'none',
    reconnect: false,
    ...(token ? { accessToken: () => token } : {}),
    ...(extra.ownerToken ? { ownerToken: extra.ownerToken } : {}),
    ...(extra.capacity !== undefined ? { capacity: extra.capacity } : {}),
  });
  clients.push(c);
  return c;
}

async function rejected(metric: string): Promise<number> {
  const text = await (await fetch(`${hub.url}/metrics`)).text();
  const line = text.split('\n').find((l) => l.startsWith(`cam_rejected_messages_total{reason="${metric}"} `));
  return line === undefined ? NaN : Number(line.split(' ').pop());
}

/** The bystander still gets a quick answer from the hub (loosely bounded: load is shared). */
async function bystanderServed(): Promise<void> {
  const t0 = Date.now();
  expect(typeof (await watcher.hubTime())).toBe('number');
  expect(Date.now() - t0).toBeLessThan(5_000);
}

beforeAll(async () => {
  hub = await startHub({ port: 0, host: '127.0.0.1', handover: { graceMs: 200 }, auth: { secret: randomBytes(32), anonymousRoles: ['pilot'] } });
  watcher = await client('watcher', 'external', { roles: ['viewer'] });
  await watcher.subscribe({ topics: ['AgentState', 'OwnershipChanged', 'AgentCommand', 'NoFlyZone', 'SarOperation', 'AgentRemoved'] });
  worker = await client('worker-real', 'worker', { roles: ['worker'], capacity: 10 });
  worker.onAdopt(() => undefined);
  service = await client('sar-service', 'service', { roles: ['service'] });
});

afterAll(async () => {
  for (const c of clients) await c.close().catch(() => undefined);
  await hub?.close();
});

describe('owner identity cannot be borrowed', () => {
  it("borrowing a live tab's ownerId to teleport its agent is refused; the tab flies on", async () => {
    const tab = await client('tab-victim');
    expect(tab.ownerToken).toMatch(/^[A-Za-z0-9_-]{43}$/);
    const { epoch } = await tab.announce(announcement('victim-1', 'tab-victim'));
    const before = await rejected('owner-token');

    await expect(client('tab-victim')).rejects.toThrow("Hello: ownerToken: owner 'tab-victim' is known to this hub; present its ownerToken");
    await expect(client('tab-victim', 'tab', { ownerToken: 'guessed-token' })).rejects.toThrow("Hello: ownerToken: not the ownerToken of owner 'tab-victim'");
    expect(await rejected('owner-token')).toBe(before + 2);

    const record = await hub.cam.store.getAgent('victim-1');
    expect(record).toMatchObject({ ownerId: 'tab-victim', connectionId: tab.connectionId, epoch });
    const seen = nextEvent(watcher, 'AgentState', (s) => s.id === 'victim-1' && s.seq === 7);
    tab.publishStates([{ ...state('victim-1', 7), epoch }]);
    expect((await seen).position).toEqual([7, 0, 50]);
    await bystanderServed();
  });

  it("taking a closed tab's agents back from the worker with its id is refused; its own token takes them home", async () => {
    const tab = await client('tab-closed');
    const kept = tab.ownerToken!;
    await tab.announce(announcement('closed-1', 'tab-closed'));
    const adopted = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'closed-1' && o.ownerId === 'worker-real');
    await tab.close();
    await adopted;

    await expect(client('tab-closed')).rejects.toThrow(/owner 'tab-closed' is known to this hub; present its ownerToken/);
    expect(await hub.cam.store.getAgent('closed-1')).toMatchObject({ ownerId: 'worker-real' });

    const home = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'closed-1' && o.ownerId === 'tab-closed' && o.reason === 'reclaimed');
    const back = await client('tab-closed', 'tab', { ownerToken: kept });
    expect(back.ownerToken).toBe(kept);
    await home;
    await bystanderServed();
  });

  it("a fake worker (ownerKind 'worker' without the role, huge capacity) is refused and wins no hand-over", async () => {
    const before = await rejected('forbidden');
    await expect(client('worker-fake', 'worker', { capacity: 100_000 })).rejects.toThrow("Hello: ownerKind: 'worker' needs role worker (you have: pilot)");
    expect(await rejected('forbidden')).toBe(before + 1);
    expect((await hub.cam.store.listSessions()).some((s) => s.ownerId === 'worker-fake')).toBe(false);

    const tab = await client('tab-leaving');
    await tab.announce(announcement('leaving-1', 'tab-leaving'));
    const adopted = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'leaving-1');
    await tab.close();
    expect(await adopted).toMatchObject({ ownerId: 'worker-real', ownerKind: 'worker' });
    await bystanderServed();
  });

  it('a pilot cannot say Hello as a service or a bridge either', async () => {
    await expect(client('svc-fake', 'service')).rejects.toThrow("Hello: ownerKind: 'service' needs role service (you have: pilot)");
    await expect(client('bridge-fake', 'bridge')).rejects.toThrow("Hello: ownerKind: 'bridge' needs role bridge (you have: pilot)");
  });
});

describe('roles', () => {
  it("an 'external' removing a live tab's agent with reason operator is refused", async () => {
    const tab = await client('tab-live');
    await tab.announce(announcement('live-1', 'tab-live'));
    const attacker = await client('external-1', 'external');
    await expect(attacker.removeAgent({ id: 'live-1', reason: 'operator' })).rejects.toThrow("RemoveAgent: reason: 'operator' needs role operator (you have: pilot)");
    await expect(attacker.removeAgent({ id: 'live-1', reason: 'removed' })).rejects.toThrow(/owned by 'tab-live'/);
    expect(await hub.cam.store.getAgent('live-1')).toMatchObject({ ownerId: 'tab-live' });

    // An operator may.
    const operator = await client('ops-1', 'external', { roles: ['operator'] });
    const gone = nextEvent(watcher, 'AgentRemoved', (r) => r.id === 'live-1');
    await operator.removeAgent({ id: 'live-1', reason: 'operator' });
    expect(await gone).toMatchObject({ reason: 'operator', by: 'ops-1' });
    await bystanderServed();
  });

  const zone: NoFlyZone = { id: 'sar-zone-1', area: { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 300 }, floor: 0, ceiling: 400, active: true };
  const operation: SarOperation = { id: 'sar-op-1', name: 'Pier search', area: zone.area, status: 'active' };

  it("lifting a service's no-fly zone is refused to a pilot and to another service; the publisher and an operator may", async () => {
    await service.publishNoFlyZone({ ...zone, issuedBy: 'someone-else' });
    const stored = (await hub.cam.store.contents()).zones.find((z) => z.id === zone.id);
    expect(stored?.issuedBy).toBe('sar-service');

    const pilot = await client('tab-lifter');
    await expect(pilot.publishNoFlyZone({ ...zone, active: false })).rejects.toThrow('PublishNoFlyZone: needs one of the roles operator, service (you have: pilot)');
    const rival = await client('rival-service', 'service', { roles: ['service'] });
    await expect(rival.publishNoFlyZone({ ...zone, active: false, issuedBy: 'sar-service' })).rejects.toThrow(
      "PublishNoFlyZone: id: zone 'sar-zone-1' was issued by 'sar-service'; changing it needs role operator (you have: service)",
    );
    expect((await hub.cam.store.contents()).zones.map((z) => z.id)).toContain(zone.id);

    const operator = await client('ops-2', 'external', { roles: ['operator'] });
    const lifted = nextEvent(watcher, 'NoFlyZone', (z) => z.id === zone.id && !z.active);
    await operator.publishNoFlyZone({ ...zone, active: false });
    expect((await lifted).issuedBy).toBe('ops-2');
    await bystanderServed();
  });

  it("ending a service's SAR operation is refused to anyone but its publisher or an operator", async () => {
    await service.publishSarOperation(operation);
    const pilot = await client('tab-ender');
    await expect(pilot.publishSarOperation({ ...operation, status: 'ended' })).rejects.toThrow('PublishSarOperation: needs one of the roles operator, service (you have: pilot)');
    const rival = await client('rival-service-2', 'service', { roles: ['service'] });
    await expect(rival.publishSarOperation({ ...operation, status: 'ended' })).rejects.toThrow(/operation 'sar-op-1' was issued by 'sar-service'; changing it needs role operator/);
    expect((await hub.cam.store.contents()).operations.map((o) => o.id)).toContain(operation.id);
    const ended = nextEvent(watcher, 'SarOperation', (o) => o.id === operation.id && o.status === 'ended');
    await service.publishSarOperation({ ...operation, status: 'ended' });
    expect((await ended).issuedBy).toBe('sar-service');
    await bystanderServed();
  });

  it('another service may take over an operation a service only announced (a scenario runner\'s scripted event)', async () => {
    const runner = await client('cam-run-pier', 'service', { roles: ['service'] });
    const announced: SarOperation = { ...operation, id: 'sar-op-announced', status: 'announced' };
    await runner.publishSarOperation(announced);
    const sar = await client('sar-service-2', 'service', { roles: ['service'] });
    const active = nextEvent(watcher, 'SarOperation', (o) => o.id === announced.id && o.status === 'active');
    await sar.publishSarOperation({ ...announced, status: 'active' });
    expect((await active).issuedBy).toBe('sar-service-2');
    // Once active it is the SAR service's: the runner may no longer change it.
    await expect(runner.publishSarOperation({ ...announced, status: 'ended' })).rejects.toThrow(/operation 'sar-op-announced' was issued by 'sar-service-2'/);
    await sar.publishSarOperation({ ...announced, status: 'ended' });
    await bystanderServed();
  });

  it("commands with issuedBy 'sar-service' carry the sender's ownerId; a pilot commands only its own agents", async () => {
    const victim = await client('tab-commanded');
    await victim.announce(announcement('commanded-1', 'tab-commanded'));
    const pilot = await client('tab-forger');
    await pilot.announce(announcement('forger-1', 'tab-forger'));

    await expect(pilot.sendCommand({ agentId: 'commanded-1', command: { kind: 'hold' }, issuedBy: 'sar-service' })).rejects.toThrow(
      "SendCommand: agentId: agent 'commanded-1' is owned by 'tab-commanded'; needs one of the roles operator, service (you have: pilot)",
    );
    const seen = nextEvent(watcher, 'AgentCommand', (c) => c.agentId === 'forger-1');
    await pilot.sendCommand({ agentId: 'forger-1', command: { kind: 'hold' }, issuedBy: 'sar-service' });
    expect((await seen).issuedBy).toBe('tab-forger');

    // A service commands any agent (convoy, SAR and deconfliction services direct others' vehicles).
    const told = nextEvent(victim, 'AgentCommand', (c) => c.agentId === 'commanded-1');
    await service.sendCommand({ agentId: 'commanded-1', command: { kind: 'hold' }, issuedBy: 'anyone' });
    expect((await told).issuedBy).toBe('sar-service');
    await bystanderServed();
  });

  it('a viewer may watch but not fly', async () => {
    await expect(watcher.announce(announcement('viewer-1', 'watcher', 'external'))).rejects.toThrow('Announce: needs one of the roles pilot, service, worker, bridge (you have: viewer)');
    await until(async () => (await hub.cam.store.getAgent('viewer-1')) === undefined, 1_000, 'no agent');
    expect((await watcher.getSnapshot()).world.name).toBeTruthy();
  });
});
