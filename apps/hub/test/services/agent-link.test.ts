import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { AgentLink, type CamClient } from '@cam/client';
import type { AgentState, ConvoyPlan, OwnershipChanged } from '@cam/protocol';
import { AgentHost } from '@cam/sim';
import type { RunningHub } from '../../src/server';
import { catchUp } from '@cam/services';
import { announcement, connect, cutSocket, nextEvent, startHandoverHub, state, until } from './worker/helpers';
import { startCamHub } from '../cam/helpers';

// AgentLink against the real AgentHost and real CamClients on a real hub: announce, publish, commands,
// convoy plans, adoption (AdoptAgents), release, ownership changes and a full reconnect that makes
// the link announce its agents again.

interface Linked {
  client: CamClient;
  host: AgentHost;
  link: AgentLink<AgentHost>;
  warnings: string[];
}

async function linked(client: CamClient, ownerId: string, ownerKind: 'service' | 'worker' | 'tab', worker = false): Promise<Linked> {
  const host = new AgentHost({ dt: 0.02, publishHz: 10 });
  const warnings: string[] = [];
  const link = new AgentLink(host, {
    ownerId,
    ownerKind,
    warn: (m) => warnings.push(m),
    ...(worker ? { dropWhenOffline: true, catchUp: (s, age) => catchUp(s, age, host.dt).snapshot } : {}),
  });
  await link.connect(client);
  link.run(20);
  return { client, host, link, warnings };
}

function close(l: Linked | undefined): Promise<void> {
  if (!l) return Promise.resolve();
  l.link.disconnect();
  return l.client.close().catch(() => undefined);
}

describe('AgentLink on a hub with worker hand-over', () => {
  let hub: RunningHub;
  let watcher: CamClient;
  let owner: Linked;
  let worker: Linked;

  beforeAll(async () => {
    hub = await startHandoverHub({ graceMs: 800 });
    watcher = await connect(hub, 'link-watcher', 'external');
    await watcher.subscribe({ topics: ['AgentAnnouncement', 'AgentState', 'OwnershipChanged', 'AgentRemoved'] });
    owner = await linked(await connect(hub, 'link-owner', 'service'), 'link-owner', 'service');
    worker = await linked(await connect(hub, 'link-worker', 'worker', { capacity: 20, statefulReconnect: false }), 'link-worker', 'worker', true);
  });

  afterAll(async () => {
    await close(owner);
    await close(worker);
    await watcher?.close();
    await hub?.close();
  });

  it('announces a spawned agent, publishes its states under its epoch, and obeys commands addressed to it', async () => {
    const announced = nextEvent(watcher, 'AgentAnnouncement', (a) => a.id === 'own-1');
    const initial = owner.host.spawn({ id: 'own-1', type: 'quadrotor', position: [0, 0, 50] });
    const epoch = await owner.link.announce({ id: 'own-1', type: 'quadrotor', ownerId: 'link-owner', ownerKind: 'service', name: 'Own 1', state: initial });
    expect(epoch).toBeGreaterThan(0);
    expect(await announced).toMatchObject({ ownerId: 'link-owner', ownerKind: 'service' });
    expect(owner.link.owned()).toEqual(['own-1']);

    // Due states reach the hub with the epoch the host stamps, seq growing.
    const first = await nextEvent(watcher, 'AgentState', (s) => s.id === 'own-1');
    const second = await nextEvent(watcher, 'AgentState', (s) => s.id === 'own-1' && s.seq > first.seq);
    expect(first.epoch).toBe(epoch);
    expect(second.epoch).toBe(epoch);

    // A command from someone else, through the hub, is applied to the host.
    await watcher.sendCommand({ agentId: 'own-1', command: { kind: 'waypoints', waypoints: [[300, 0, 50]], speed: 10 }, issuedBy: 'link-watcher' });
    const moving = await nextEvent(watcher, 'AgentState', (s) => s.id === 'own-1' && s.mode === 'waypoint' && s.position[0] > 3, 5_000);
    expect(moving.velocity[0]).toBeGreaterThan(0);
    expect(owner.host.state('own-1')?.mode).toBe('waypoint');
    expect(owner.warnings).toEqual([]);
  });

  it('a refused announcement takes the agent out of the host and rejects with the hub error', async () => {
    const s = owner.host.spawn({ id: 'own-1b', type: 'quadrotor', position: [0, 10, 50] });
    await expect(owner.link.announce({ id: 'own-1b', type: 'quadrotor', ownerId: 'someone-else', ownerKind: 'service', name: 'x', state: s })).rejects.toThrow(/ownerId/);
    expect(owner.host.has('own-1b')).toBe(false);
    expect(owner.link.owned()).not.toContain('own-1b');
  });

  it('hands convoy plans to the host (members fly them) and reports a plan the host refuses', async () => {
    const ids = ['cv-1', 'cv-2'];
    for (const [i, id] of ids.entries()) {
      const s = owner.host.spawn({ id, type: 'quadrotor', position: [0, 100 + 20 * i, 60], mode: 'hold' });
      await owner.link.announce({ id, type: 'quadrotor', ownerId: 'link-owner', ownerKind: 'service', name: id, state: s });
      owner.host.command(id, { kind: 'convoy', convoyId: 'cv' });
    }
    const plan: ConvoyPlan = {
      id: 'cv',
      leaderId: 'cv-1',
      members: ids,
      nominalRoute: [
        [0, 100, 60],
        [1000, 100, 60],
      ],
      route: [
        [0, 100, 60],
        [1000, 100, 60],
      ],
      revision: 0,
      params: { beta: 1, sigma: 80, spacing: 20, minSeparation: 8 },
      speed: 10,
      status: 'enroute',
    };
    await watcher.publishConvoyPlan(plan);
    // With the plan, the leader flies the route east; without it, a member holds where it is.
    const flying = await nextEvent(watcher, 'AgentState', (s) => s.id === 'cv-1' && s.mode === 'convoy' && s.velocity[0] > 2, 8_000);
    expect(flying.epoch).toBe(owner.link.epochOf('cv-1'));

    await watcher.publishConvoyPlan({ ...plan, id: 'cv-bad', leaderId: 'not-a-member' });
    await until(() => owner.warnings.some((w) => w.startsWith('convoy plan cv-bad refused: ') && w.includes('leaderId')), 3_000, 'the refusal of the bad plan');
  });

  it('adopts the agents the hub hands over (AdoptAgents): flown on from the old state, clock carried on, new epoch', async () => {
    const tab = await connect(hub, 'link-tab');
    const { epoch } = await tab.announce(announcement('tab-1', 'link-tab', [0, -50, 50]));
    await tab.sendCommand({ agentId: 'tab-1', command: { kind: 'waypoints', waypoints: [[400, -50, 50]], speed: 10 }, issuedBy: 'link-tab' });
    tab.publishStates([{ ...state('tab-1', 1, [20, -50, 50], [10, 0, 0]), t: 12, mode: 'waypoint', epoch }]);
    await until(async () => (await hub.cam.store.getAgent('tab-1'))?.state.seq === 1, 2_000, 'the last state at the hub');

    const moved = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'tab-1');
    await tab.close();
    const change = await moved;
    expect(change).toMatchObject({ ownerId: 'link-worker', reason: 'owner-left' });
    await until(() => worker.link.owned().includes('tab-1'), 2_000, 'the worker link to adopt');
    expect(worker.link.epochOf('tab-1')).toBe(change.epoch);

    const first = await nextEvent(watcher, 'AgentState', (s) => s.id === 'tab-1' && s.epoch === change.epoch, 3_000);
    expect(first.position[0]).toBeGreaterThanOrEqual(20);
    expect(first.t).toBeGreaterThanOrEqual(12); // the previous owner's clock, carried on
    expect(first.mode).toBe('waypoint');

    // Commands reach the adopter; the old owner is not asked.
    await watcher.sendCommand({ agentId: 'tab-1', command: { kind: 'hold', position: [first.position[0], -50, 80] }, issuedBy: 'link-watcher' });
    await nextEvent(watcher, 'AgentState', (s) => s.id === 'tab-1' && s.position[2] > 55 && s.mode === 'hold', 5_000);

    // The tab comes back with its ownerId: the hub gives the agent back, the worker link lets go of it.
    const back = await connect(hub, 'link-tab');
    await back.subscribe({ topics: ['OwnershipChanged'] });
    await until(() => !worker.host.has('tab-1'), 3_000, 'the worker link to let go after the reclaim');
    expect(worker.link.owned()).not.toContain('tab-1');
    await back.removeAgent({ id: 'tab-1', reason: 'removed' });
    await back.close();
  });

  it('releases agents: the hub gives them to a worker and the releasing host stops flying them', async () => {
    const s = owner.host.spawn({ id: 'rel-1', type: 'quadrotor', position: [0, -150, 50] });
    const epoch = await owner.link.announce({ id: 'rel-1', type: 'quadrotor', ownerId: 'link-owner', ownerKind: 'service', name: 'rel', state: s });
    const moved = nextEvent(watcher, 'OwnershipChanged', (o: OwnershipChanged) => o.id === 'rel-1');
    await owner.link.release(['rel-1']);
    expect(await moved).toMatchObject({ ownerId: 'link-worker', reason: 'assigned', epoch: epoch + 1 });
    expect(owner.host.has('rel-1')).toBe(false);
    expect(owner.link.owned()).not.toContain('rel-1');
    await until(() => worker.host.has('rel-1'), 2_000, 'the worker link to fly it');
    const next = await nextEvent(watcher, 'AgentState', (x) => x.id === 'rel-1', 3_000);
    expect(next.epoch).toBe(epoch + 1);
  });

  it('an owner back on a new connection within the grace period: reclaimed, and its states carry the new epoch', async () => {
    const client = await connect(hub, 'link-back', 'tab', { reconnect: true, statefulReconnect: false, retryDelaysMs: [0, 100] });
    const back = await linked(client, 'link-back', 'tab');
    try {
      const s = back.host.spawn({ id: 'back-1', type: 'quadrotor', position: [0, 300, 50] });
      const epoch = await back.link.announce({ id: 'back-1', type: 'quadrotor', ownerId: 'link-back', ownerKind: 'tab', name: 'Back 1', state: s });
      const reclaimed = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'back-1', 5_000);
      cutSocket(client);
      expect(await reclaimed).toMatchObject({ ownerId: 'link-back', reason: 'reclaimed', epoch: epoch + 1 });
      await until(() => back.link.epochOf('back-1') === epoch + 1, 3_000, 'the link to take the new epoch');
      const next = await nextEvent(watcher, 'AgentState', (x) => x.id === 'back-1' && x.epoch === epoch + 1, 3_000);
      expect(next.id).toBe('back-1');
      expect(worker.host.has('back-1')).toBe(false);
      // Only the refusals of the convoy test's bad plan, which is in every snapshot.
      expect(back.warnings.filter((w) => !w.startsWith('convoy plan cv-bad refused'))).toEqual([]);
      await back.link.remove('back-1');
    } finally {
      await close(back);
    }
  });

  it('a returning owner with lastKnown (a reloaded tab) adopts its agents back from the snapshot, through a host that answers with promises', async () => {
    const first = await connect(hub, 'link-reload');
    const { epoch } = await first.announce(announcement('reload-1', 'link-reload', [0, 400, 50]));
    const toWorker = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'reload-1' && o.ownerId === 'link-worker');
    await first.close();
    await toWorker;
    await until(() => worker.host.has('reload-1'), 2_000, 'the worker link to fly it');

    // The reloaded tab: a fresh host, in the manner of the tab's worker proxy (adopt and command answer later).
    const sim = new AgentHost({ dt: 0.02, publishHz: 10 });
    const later = <T>(f: () => T) =>
      new Promise<T>((resolve, reject) =>
        setTimeout(() => {
          try {
            resolve(f());
          } catch (e) {
            reject(e as Error);
          }
        }, 5),
      );
    const proxy = {
      has: (id: string) => sim.has(id),
      ids: () => sim.ids(),
      adopt: (snapshot: Parameters<AgentHost['adopt']>[0]) => later(() => sim.adopt(snapshot)),
      remove: (id: string) => sim.remove(id),
      setEpoch: (id: string, e: number) => (sim.has(id) ? sim.setEpoch(id, e) : undefined),
      command: (id: string, c: Parameters<AgentHost['command']>[1]) => later(() => sim.command(id, c)),
      setConvoy: (plan: ConvoyPlan) => sim.setConvoy(plan),
      observe: (states: readonly AgentState[]) => sim.observe(states),
      forget: (id: string) => sim.forget(id),
    };
    const warnings: string[] = [];
    const client = await connect(hub, 'link-reload');
    const tabLink = new AgentLink(proxy, { ownerId: 'link-reload', ownerKind: 'tab', lastKnown: () => undefined, warn: (m) => warnings.push(m) });
    try {
      await tabLink.connect(client);
      await until(() => sim.has('reload-1'), 2_000, 'the returning owner to adopt from the snapshot');
      const mine = tabLink.epochOf('reload-1')!;
      expect(mine).toBeGreaterThan(epoch);
      await until(() => !worker.host.has('reload-1'), 2_000, 'the worker link to let go');
      // It flies and publishes under its epoch (the tab's loop runs in its worker; here, by hand).
      sim.advance(0.2);
      tabLink.publish(sim.takeDue());
      await until(async () => (await hub.cam.store.getAgent('reload-1'))?.state.epoch === mine, 2_000, 'its state at the hub');
      // A command through the hub reaches the host that answers later.
      await watcher.sendCommand({ agentId: 'reload-1', command: { kind: 'land' }, issuedBy: 'link-watcher' });
      await until(() => sim.state('reload-1')?.mode === 'land', 2_000, 'the command applied');
      expect(warnings.filter((w) => !w.startsWith('convoy plan cv-bad refused'))).toEqual([]);
      await tabLink.remove('reload-1');
    } finally {
      tabLink.disconnect();
      await client.close();
    }
  });

  it('removes its agents from the world on purpose', async () => {
    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === 'own-1');
    await owner.link.remove('own-1', 'link-owner');
    expect(await removed).toMatchObject({ id: 'own-1', reason: 'removed', by: 'link-owner' });
    expect(owner.host.has('own-1')).toBe(false);
  });
});

describe('AgentLink across a full reconnect', () => {
  let hub: RunningHub;
  let watcher: CamClient;
  let owner: Linked | undefined;

  beforeAll(async () => {
    // No hand-over: an owner's agents leave the world with its connection.
    hub = await startCamHub();
    watcher = await connect(hub, 're-watcher', 'external');
    await watcher.subscribe({ topics: ['AgentAnnouncement', 'AgentState', 'AgentRemoved'] });
  });

  afterAll(async () => {
    await close(owner);
    await watcher?.close();
    await hub?.close();
  });

  it('announces again what the hub let go of while it was away, and publishes under the new epoch', async () => {
    const client = await connect(hub, 're-owner', 'service', { reconnect: true, statefulReconnect: false, retryDelaysMs: [0, 100] });
    owner = await linked(client, 're-owner', 'service');
    const s = owner.host.spawn({ id: 're-1', type: 'quadrotor', position: [10, 10, 40] });
    const epoch = await owner.link.announce({ id: 're-1', type: 'quadrotor', ownerId: 're-owner', ownerKind: 'service', name: 'Re 1', state: s });
    owner.host.command('re-1', { kind: 'velocity', velocity: [5, 0, 0] });
    await nextEvent(watcher, 'AgentState', (x) => x.id === 're-1' && x.position[0] > 11);

    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === 're-1', 5_000);
    const again = nextEvent(watcher, 'AgentAnnouncement', (a) => a.id === 're-1', 10_000);
    cutSocket(client);
    expect(await removed).toMatchObject({ reason: 'owner-left' });
    const reannounced = await again;
    // Announced from where it had flown to, not from where it was spawned.
    expect(reannounced.state.position[0]).toBeGreaterThan(11);
    // A new record on the new connection (epochs start again at 1), and the link stamps its epoch.
    const record = await until(async () => {
      const r = await hub.cam.store.getAgent('re-1');
      return r?.connectionId === client.connectionId ? r : undefined;
    }, 3_000, 'the agent on the new connection');
    const newEpoch = owner.link.epochOf('re-1')!;
    expect(newEpoch).toBe(record.epoch);
    expect(epoch).toBeGreaterThan(0);
    const later: AgentState = await nextEvent(watcher, 'AgentState', (x) => x.id === 're-1' && x.epoch === newEpoch, 5_000);
    expect(later.velocity[0]).toBeGreaterThan(2); // still flying its command
    expect(owner.warnings.filter((w) => !w.startsWith('publish'))).toEqual([]);
  });
});
