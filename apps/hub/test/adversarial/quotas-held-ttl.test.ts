// Held agents expire: an owner that leaves while no worker has room no longer keeps its agents in the
// world forever. On the in-memory pair and a ManualClock, so the 10-minute TTL takes no time.
import { afterEach, describe, expect, it } from 'vitest';
import { DEFAULT_HELD_TTL_MS } from '../../src/cam/handover/policy';
import { CamTestHub, announcement } from '../cam/unit/support/cam-hub';

const RETRY = 1_000;

let hub: CamTestHub;
afterEach(async () => {
  await hub?.close();
});

describe('held agents', () => {
  it('expire after CAM_HELD_TTL (10 min by default) with AgentRemoved reason expired; a bystander keeps its own', async () => {
    expect(DEFAULT_HELD_TTL_MS).toBe(600_000);
    hub = CamTestHub.create({ handover: { graceMs: 0, retryMs: RETRY } });
    const watcher = await hub.connect('watcher', 'external');
    await watcher.call('Subscribe', { topics: ['AgentRemoved'] });
    const bystander = await hub.connect('tab-by');
    await bystander.call('Announce', announcement('by-1', 'tab-by'));
    const tab = await hub.connect('tab-1');
    for (const id of ['h1', 'h2']) await tab.call('Announce', announcement(id, 'tab-1'));

    tab.close();
    await hub.settle();
    // No worker: the hub holds them.
    expect(hub.handover!.heldAgents().sort()).toEqual(['h1', 'h2']);

    // The bystander keeps talking (the pair sends no pings), so its client timeout never fires.
    for (let t = 0; t < DEFAULT_HELD_TTL_MS - RETRY; t += 10_000) {
      await bystander.call('Time');
      await watcher.call('Time');
      await hub.advance(Math.min(10_000, DEFAULT_HELD_TTL_MS - RETRY - t));
    }
    expect(hub.handover!.heldAgents().sort()).toEqual(['h1', 'h2']);
    expect(watcher.received('AgentRemoved')).toEqual([]);

    await hub.advance(RETRY);
    expect(hub.handover!.heldCount()).toBe(0);
    expect(watcher.received('AgentRemoved').map((r) => [r.id, r.reason]).sort()).toEqual([
      ['h1', 'expired'],
      ['h2', 'expired'],
    ]);
    const { agents } = await hub.cam.store.contents();
    expect(agents.map((a) => a.announcement.id)).toEqual(['by-1']);
    expect(await bystander.call('Time')).toBe(hub.clock.now());
  });

  it('the TTL runs from when an agent was first held, across retries that find no room', async () => {
    hub = CamTestHub.create({ handover: { graceMs: 0, retryMs: RETRY, heldTtlMs: 5_000 } });
    const tab = await hub.connect('tab-1');
    await tab.call('Announce', announcement('h1', 'tab-1'));
    tab.close();
    await hub.settle();
    // A full worker arrives: every retry offers h1 again and finds no room.
    const worker = await hub.connect('worker-1', 'worker', { capacity: 1 });
    const other = await hub.connect('tab-2');
    await other.call('Announce', announcement('w1', 'tab-2'));
    other.close();
    await hub.settle();
    expect(worker.received('AdoptAgents').flatMap((a) => a.agents.map((s) => s.announcement.id))).toEqual(['h1']);
    // h1 went to the worker; w1 is held now, its TTL counted from this moment.
    const heldAt = hub.clock.now();
    expect(hub.handover!.heldAgents()).toEqual(['w1']);
    await hub.advance(4_000);
    expect(hub.handover!.heldAgents()).toEqual(['w1']);
    await hub.advance(1_000);
    expect(hub.clock.now() - heldAt).toBe(5_000);
    expect(hub.handover!.heldAgents()).toEqual([]);
    expect(await hub.cam.store.getAgent('w1')).toBeUndefined();
    expect((await hub.cam.store.getAgent('h1'))!.ownerId).toBe('worker-1');
  });
});
