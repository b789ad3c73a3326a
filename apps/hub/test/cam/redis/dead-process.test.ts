// A hub process that stops without a goodbye (its Redis connections gone, no heartbeat, no disconnect
// handling), with another hub process on the same world: the survivor takes the dead process's
// sessions over once its heartbeat lapses. A tab that reconnects to the survivor keeps its agent; the
// agent of a tab that never comes back goes to a worker on the survivor. One owner per agent throughout.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import { startRedis, type TestRedis } from '@cam/testing';
import type { RunningHub } from '../../../src/server';
import { announcement, connect, startCamHub, until } from '../helpers';

describe('a hub process dies', () => {
  let redis: TestRedis;
  let a: RunningHub;
  let b: RunningHub;
  const clients: CamClient[] = [];

  beforeAll(async () => {
    redis = await startRedis();
    const options = { redis: { url: redis.url, processTtlMs: 600 }, handover: { graceMs: 300, retryMs: 100 } };
    a = await startCamHub(options);
    b = await startCamHub(options);
  });
  afterAll(async () => {
    await Promise.all(clients.map((c) => c.close().catch(() => {})));
    await b?.close();
    await redis?.stop();
  });

  it('the survivor hands its agents on: the owner that comes back keeps its own, a worker adopts the rest', async () => {
    const adopted: string[] = [];
    const worker = await connect(b, 'worker-b', 'worker', { capacity: 10 });
    clients.push(worker);
    worker.onAdopt((adoption) => adopted.push(...adoption.agents.map((x) => x.announcement.id)));
    const tokens = new Map<string, string>();
    const tabs = [];
    for (const id of ['tab-back', 'tab-gone']) {
      const tab = await connect(a, id, 'tab', { reconnect: false, onOwnerToken: (t) => tokens.set(id, t) });
      clients.push(tab);
      await tab.announce(announcement(`${id}-agent`, id));
      tabs.push(tab);
    }
    const epochs = new Map<string, number>();
    for (const id of ['tab-back-agent', 'tab-gone-agent']) epochs.set(id, (await b.cam.store.getAgent(id))!.epoch);

    // A stops as a killed process would, as far as the world is concerned: Redis hears nothing more from it.
    await a.redis!.link.close();
    await a.close();

    const back = await connect(b, 'tab-back', 'tab', { ownerToken: tokens.get('tab-back')! });
    clients.push(back);
    await until(async () => (await b.cam.store.getAgent('tab-back-agent'))?.connectionId === back.connectionId, 10_000, "tab-back's agent back on its new connection");
    await until(() => adopted.includes('tab-gone-agent'), 10_000, "the worker on B to adopt tab-gone's agent");
    const kept = (await b.cam.store.getAgent('tab-back-agent'))!;
    const moved = (await b.cam.store.getAgent('tab-gone-agent'))!;
    expect(kept).toMatchObject({ ownerId: 'tab-back' });
    expect(kept.epoch).toBeGreaterThan(epochs.get('tab-back-agent')!);
    expect(moved).toMatchObject({ ownerId: 'worker-b', connectionId: worker.connectionId, home: 'tab-gone' });
    expect(moved.epoch).toBe(epochs.get('tab-gone-agent')! + 1);
    expect(adopted).not.toContain('tab-back-agent');
    // Every agent on exactly one connection, the one its record names.
    expect((await b.cam.store.agentsOfConnection(back.connectionId)).map((r) => r.announcement.id)).toEqual(['tab-back-agent']);
    expect((await b.cam.store.agentsOfConnection(worker.connectionId)).map((r) => r.announcement.id)).toEqual(['tab-gone-agent']);
    expect(await (await fetch(`${b.url}/metrics`)).text()).toMatch(/cam_redis_reaped_sessions_total [2-9]/);
  });
});
