import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { OwnershipChanged } from '@cam/protocol';
import type { RunningHub } from '../../../src/server';
import { announcement, connect, cutSocket, nextEvent, startHandoverHub, startWorker, state, until, type WorkerProcess } from './helpers';

// The hand-over end to end: a real hub, a worker process, simulated tabs over the official client.

describe('worker hand-over', () => {
  let hub: RunningHub;
  let worker: WorkerProcess;
  let watcher: CamClient;

  beforeAll(async () => {
    hub = await startHandoverHub({ graceMs: 1_500 });
    worker = await startWorker(hub, 'worker-a', 50);
    watcher = await connect(hub, 'watcher', 'external');
    await watcher.subscribe({ topics: ['OwnershipChanged', 'AgentState', 'AgentRemoved'] });
  });

  afterAll(async () => {
    await watcher?.close();
    await worker?.stop();
    await hub?.close();
  });

  it('a tab that closes cleanly: the worker owns its agents at once, flies the route on, obeys commands', async () => {
    const tab = await connect(hub, 'tab-clean');
    const { epoch } = await tab.announce(announcement('clean-1', 'tab-clean', [0, 0, 50]));
    await tab.sendCommand({ agentId: 'clean-1', command: { kind: 'waypoints', waypoints: [[400, 0, 50]], speed: 10 }, issuedBy: 'tab-clean' });
    // The tab "flew" it to x = 20 at 10 m/s before it closed.
    const sent = Date.now();
    tab.publishStates([{ ...state('clean-1', 1, [20, 0, 50], [10, 0, 0]), mode: 'waypoint', epoch }]);
    await until(async () => (await hub.cam.store.getAgent('clean-1'))?.state.seq === 1, 2_000, 'the last state at the hub');

    const adopted = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'clean-1');
    const t0 = Date.now();
    await tab.close();
    const change = await adopted;
    // A sanity bound: "at once, not after the grace period" is pinned on a test clock in
    // apps/hub/test/cam/unit/handover.test.ts; bench/handover measures the hand-over latency.
    expect(Date.now() - t0).toBeLessThan(10_000);
    expect(change).toMatchObject({ id: 'clean-1', ownerId: 'worker-a', ownerKind: 'worker', previousOwnerId: 'tab-clean', reason: 'owner-left' });
    expect(change.epoch).toBeGreaterThan(epoch);

    // The first state from the worker continues from x = 20, moving east, under the new epoch; no jump back.
    const first = await nextEvent(watcher, 'AgentState', (s) => s.id === 'clean-1', 2_000);
    expect(first.epoch).toBe(change.epoch);
    expect(first.seq).toBeGreaterThan(1);
    expect(first.position[0]).toBeGreaterThanOrEqual(20);
    // No jump forward either: at most the 10 m/s it flies for the time since that state (load-proof).
    expect(first.position[0]).toBeLessThan(20 + 10 * ((Date.now() - sent) / 1000) + 5);
    expect(first.velocity[0]).toBeGreaterThan(5);
    expect(first.t).toBeGreaterThanOrEqual(0.1);
    const later = await nextEvent(watcher, 'AgentState', (s) => s.id === 'clean-1' && s.position[0] > first.position[0] + 3, 3_000);
    expect(later.mode).toBe('waypoint');

    // A new command from someone else reaches the worker, which obeys it.
    await watcher.sendCommand({ agentId: 'clean-1', command: { kind: 'hold', position: [later.position[0], 0, 80] }, issuedBy: 'watcher' });
    const climbing = await nextEvent(watcher, 'AgentState', (s) => s.id === 'clean-1' && s.position[2] > 55, 5_000);
    expect(climbing.mode).toBe('hold');
  });

  it('the old owner is refused after the hand-over, and a stale epoch is refused with a clear error', async () => {
    const tab = await connect(hub, 'tab-stale');
    const { epoch } = await tab.announce(announcement('stale-1', 'tab-stale', [0, 50, 50]));
    const errors: string[] = [];
    tab.onError((e) => errors.push(e.message));
    // Handed over on purpose while the tab stays connected; the tab goes on publishing: refused.
    const moved = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'stale-1');
    await tab.releaseAgents({ ids: ['stale-1'] });
    const change = await moved;
    expect(change).toMatchObject({ ownerId: 'worker-a', reason: 'assigned', epoch: epoch + 1 });
    tab.publishState({ ...state('stale-1', 99, [0, 50, 50]), epoch });
    await until(() => errors.length > 0, 3_000, 'the refusal of the former owner');
    expect(errors[0]).toBe("AgentStateBatch: states.0.id: agent 'stale-1' is owned by 'worker-a', not by 'tab-stale'");
    await expect(tab.releaseAgents({ ids: ['stale-1'] })).rejects.toThrow(/ReleaseAgents: ids.0: agent 'stale-1' is owned by 'worker-a'/);
    await expect(tab.announce(announcement('stale-1', 'tab-stale', [0, 50, 50]))).rejects.toThrow(/already owned by 'worker-a'/);
    await tab.close();

    // Back on a new connection it reclaims the agent (epoch + 1); a state under the worker's epoch is stale.
    const back = await connect(hub, 'tab-stale');
    const snap = await back.subscribe({ topics: ['OwnershipChanged'] });
    const mine = snap.agents.find((a) => a.announcement.id === 'stale-1')!;
    expect(mine.announcement.ownerId).toBe('tab-stale');
    expect(mine.epoch).toBe(change.epoch + 1);
    const refused: string[] = [];
    back.onError((e) => refused.push(e.message));
    back.publishState({ ...state('stale-1', 100, [0, 50, 50]), epoch: change.epoch });
    await until(() => refused.length > 0, 3_000, 'the refusal of the stale epoch');
    expect(refused[0]).toBe(`AgentStateBatch: states.0.epoch: ${change.epoch} is not the current ownership epoch ${mine.epoch} of agent 'stale-1'`);
    await back.removeAgent({ id: 'stale-1', reason: 'removed' });
    await back.close();
  });

  it('a tab that comes back with its ownerId reclaims its agents; the worker lets go; epochs only grow', async () => {
    const tab = await connect(hub, 'tab-home');
    await tab.announce(announcement('home-1', 'tab-home', [0, -50, 50]));
    await tab.announce(announcement('home-2', 'tab-home', [0, -60, 50]));
    const epochs = new Map<string, number[]>();
    const offEpochs = watcher.on('OwnershipChanged', (o: OwnershipChanged) => {
      if (!o.id.startsWith('home-')) return;
      epochs.set(o.id, [...(epochs.get(o.id) ?? []), o.epoch]);
    });
    await tab.close();
    await until(async () => (await hub.cam.store.getAgent('home-2'))?.ownerId === 'worker-a' && (await hub.cam.store.getAgent('home-1'))?.ownerId === 'worker-a', 2_000, 'the worker to own both');

    const back = await connect(hub, 'tab-home');
    const snapshot = await back.subscribe({ topics: ['OwnershipChanged'] });
    const mine = snapshot.agents.filter((a) => a.announcement.ownerId === 'tab-home').map((a) => a.announcement.id).sort();
    expect(mine).toEqual(['home-1', 'home-2']);
    for (const a of snapshot.agents.filter((x) => x.announcement.id.startsWith('home-'))) {
      expect(a.receivedAt).toBeTypeOf('number');
      // The tab publishes under the epoch the snapshot names, and the hub accepts it.
      back.publishState({ ...a.state, seq: a.state.seq + 1, epoch: a.epoch });
    }
    await until(async () => (await hub.cam.store.getAgent('home-1'))?.state.epoch === snapshot.agents.find((a) => a.announcement.id === 'home-1')!.epoch, 2_000, 'the returned tab to publish');
    // The worker no longer publishes them: its states would be refused, and it stopped flying them.
    const rec = await hub.cam.store.getAgent('home-1');
    expect(rec?.connectionId).toBe(back.connectionId);
    offEpochs();
    for (const list of epochs.values()) {
      expect(list.length).toBe(2);
      expect(list[1]).toBeGreaterThan(list[0]);
    }
    await back.removeAgent({ id: 'home-1', reason: 'removed' });
    await back.removeAgent({ id: 'home-2', reason: 'removed' });
    await back.close();
  });

  it('an abrupt loss keeps ownership for the grace period, then the worker adopts', async () => {
    const tab = await connect(hub, 'tab-cut', 'tab', { statefulReconnect: false });
    await tab.announce(announcement('cut-1', 'tab-cut', [0, 100, 50]));
    const t0 = Date.now();
    // Cut the socket under the client: the hub sees a transport loss, not a Close.
    const moved = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'cut-1', 15_000);
    cutSocket(tab);
    const change = await moved;
    const elapsed = Date.now() - t0;
    expect(change.ownerId).toBe('worker-a');
    expect(elapsed).toBeGreaterThanOrEqual(1_400);
    // Not before the grace period (above); after it, only a sanity bound: the exact timing is pinned
    // on a test clock in apps/hub/test/cam/unit/handover.test.ts.
    expect(elapsed).toBeLessThan(15_000);
    await tab.close().catch(() => undefined);
  });

  it('a tab back on a new connection within the grace period keeps its agents; none goes to the worker', async () => {
    const tab = await connect(hub, 'tab-quick', 'tab', { statefulReconnect: false });
    const { epoch } = await tab.announce(announcement('quick-1', 'tab-quick', [0, 120, 50]));
    const changes: OwnershipChanged[] = [];
    const off = watcher.on('OwnershipChanged', (o) => o.id === 'quick-1' && changes.push(o));
    cutSocket(tab);
    const back = await connect(hub, 'tab-quick');
    await until(async () => (await hub.cam.store.getAgent('quick-1'))?.connectionId === back.connectionId, 1_000, 'the agent on the new connection');
    await new Promise((r) => setTimeout(r, 1_800)); // past the grace period: nothing else moves
    off();
    expect(changes.map((c) => [c.ownerId, c.reason, c.epoch])).toEqual([['tab-quick', 'reclaimed', epoch + 1]]);
    await back.removeAgent({ id: 'quick-1', reason: 'removed' });
    await back.close();
    await tab.close().catch(() => undefined);
  });

  it('when one of two connections of a tab ends, its agents go to the other one', async () => {
    const first = await connect(hub, 'tab-twice');
    await first.announce(announcement('twice-1', 'tab-twice', [0, 130, 50]));
    const second = await connect(hub, 'tab-twice');
    const moved = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'twice-1');
    await first.close();
    expect(await moved).toMatchObject({ ownerId: 'tab-twice', ownerKind: 'tab', reason: 'reclaimed' });
    expect((await hub.cam.store.getAgent('twice-1'))?.connectionId).toBe(second.connectionId);
    await second.removeAgent({ id: 'twice-1', reason: 'removed' });
    await second.close();
  });

  it('agents removed on purpose leave the world and are not adopted', async () => {
    const tab = await connect(hub, 'tab-rm');
    await tab.announce(announcement('rm-1', 'tab-rm', [0, 150, 50]));
    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === 'rm-1');
    await tab.removeAgent({ id: 'rm-1', reason: 'removed' });
    expect(await removed).toMatchObject({ id: 'rm-1', reason: 'removed', by: 'tab-rm' });
    await tab.close();
    expect(await hub.cam.store.getAgent('rm-1')).toBeUndefined();
  });

  it('an operator ends an adopted agent; a tab may not end what it does not own', async () => {
    const tab = await connect(hub, 'tab-op');
    await tab.announce(announcement('op-1', 'tab-op', [0, 200, 50]));
    const adopted = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'op-1');
    await tab.close();
    expect((await adopted).ownerId).toBe('worker-a');
    const other = await connect(hub, 'tab-other');
    // Reason 'operator' needs the operator role (test/adversarial/roles.test.ts); as its owner, it may not.
    await expect(other.removeAgent({ id: 'op-1', reason: 'removed' })).rejects.toThrow(/AgentRemoved: id: agent 'op-1' is owned by 'worker-a', not by 'tab-other'/);
    await other.close();
    const removed = nextEvent(watcher, 'AgentRemoved', (r) => r.id === 'op-1');
    await watcher.removeAgent({ id: 'op-1', reason: 'operator' });
    expect(await removed).toMatchObject({ id: 'op-1', reason: 'operator', by: 'watcher' });
    expect(await hub.cam.store.getAgent('op-1')).toBeUndefined();
  });
});
