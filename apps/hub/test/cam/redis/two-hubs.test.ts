// Two CAM hubs in one test process, sharing one world through a real Redis (each with its own Redis
// connections, store and fan-out, as two hub processes would): states, events, commands and
// hand-overs cross between them; an outage of Redis is reported, survived and counted.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import { startRedis, type TestRedis } from '@cam/testing';
import type { RunningHub } from '../../../src/server';
import { announcement, collect, connect, nextEvent, startCamHub, state, until } from '../helpers';

describe('two hubs over Redis', () => {
  let redis: TestRedis;
  let a: RunningHub;
  let b: RunningHub;
  const clients: CamClient[] = [];
  const open = async (hub: RunningHub, ownerId: string, kind: Parameters<typeof connect>[2] = 'tab', extra: Parameters<typeof connect>[3] = {}) => {
    const c = await connect(hub, ownerId, kind, extra);
    clients.push(c);
    return c;
  };

  beforeAll(async () => {
    redis = await startRedis({ appendonly: true });
    const options = { redis: { url: redis.url, stateWriteMs: 50 }, handover: { graceMs: 300, retryMs: 100 } };
    a = await startCamHub(options);
    b = await startCamHub(options);
  });
  afterAll(async () => {
    await Promise.all(clients.map((c) => c.close().catch(() => {})));
    await Promise.all([a?.close(), b?.close()]);
    await redis?.stop();
  });

  it('a tab on A and a tab on B see each other’s agents and states, and command them', async () => {
    const tabA = await open(a, 'tab-a');
    const tabB = await open(b, 'tab-b');
    await tabA.subscribe({ topics: ['AgentAnnouncement', 'AgentState'] });
    await tabB.subscribe({ topics: ['AgentAnnouncement', 'AgentState'] });
    const seenOnB = nextEvent(tabB, 'AgentAnnouncement', (x) => x.id === 'xa-1');
    await tabA.announce(announcement('xa-1', 'tab-a'));
    expect(await seenOnB).toMatchObject({ ownerId: 'tab-a', epoch: 1 });
    const seenOnA = nextEvent(tabA, 'AgentAnnouncement', (x) => x.id === 'xb-1');
    await tabB.announce(announcement('xb-1', 'tab-b'));
    await seenOnA;

    const stateOnB = nextEvent(tabB, 'AgentState', (s) => s.id === 'xa-1' && s.seq === 3);
    tabA.publishStates([state('xa-1', 1), state('xa-1', 2), state('xa-1', 3)]);
    expect((await stateOnB).position).toEqual([3, 0, 50]);
    // No echo across processes either: A's own states never come back to it.
    const echoes = collect(tabA, 'AgentState');
    const stateOnA = nextEvent(tabA, 'AgentState', (s) => s.id === 'xb-1' && s.seq === 1);
    tabB.publishStates([state('xb-1', 1)]);
    await stateOnA;
    expect(echoes.filter((s) => s.id === 'xa-1')).toEqual([]);

    // A command from a client on B reaches the owner on A (routed by the session's process), and back.
    const operator = await open(b, 'operator-b', 'external');
    const onA = nextEvent(tabA, 'AgentCommand', (c) => c.agentId === 'xa-1');
    await operator.sendCommand({ agentId: 'xa-1', issuedBy: 'operator-b', command: { kind: 'hold' } });
    expect((await onA).issuedBy).toBe('operator-b');
    const onB = nextEvent(tabB, 'AgentCommand', (c) => c.agentId === 'xb-1');
    await tabA.sendCommand({ agentId: 'xb-1', issuedBy: 'tab-a', command: { kind: 'land' } });
    await onB;
    // Both hubs read one registry: the command and the newest state are in it.
    await until(async () => (await b.cam.store.getAgent('xa-1'))?.state.seq === 3, 3_000, 'the state written by A, read on B');
    expect((await b.cam.store.getAgent('xa-1'))!.command).toEqual({ kind: 'hold' });
  });

  it('a worker on B adopts the agents of a tab on A that closed; the tab reclaims them on B', async () => {
    const adoptions: string[][] = [];
    const worker = await open(b, 'worker-b', 'worker', { capacity: 10 });
    worker.onAdopt((adoption) => adoptions.push(adoption.agents.map((x) => x.announcement.id)));
    let ownerToken = '';
    const tab = await open(a, 'tab-leaving', 'tab', { onOwnerToken: (token) => (ownerToken = token) });
    const { epoch } = await tab.announce(announcement('leaving-1', 'tab-leaving'));
    await tab.close();
    await until(() => adoptions.some((ids) => ids.includes('leaving-1')), 5_000, 'AdoptAgents on B for the agent of the tab that left A');
    const adopted = (await a.cam.store.getAgent('leaving-1'))!;
    expect(adopted).toMatchObject({ ownerId: 'worker-b', connectionId: worker.connectionId, home: 'tab-leaving' });
    expect(adopted.epoch).toBe(epoch + 1);

    // The tab comes back, on B this time: it says Hello and its agent comes home.
    const back = await open(b, 'tab-leaving', 'tab', { ownerToken });
    await until(async () => (await a.cam.store.getAgent('leaving-1'))?.connectionId === back.connectionId, 5_000, 'the reclaim on B');
    expect((await a.cam.store.getAgent('leaving-1'))!.epoch).toBe(epoch + 2);
  });

  it('Redis restarts under load: /healthz says 503 with the reason, calls fail with a clear error, the hubs stay up; on return they resync, stream on and count the gap', async () => {
    const owner = await open(a, 'tab-outage');
    const refusals: { reason: string; message: string }[] = [];
    owner.onStatesRefused((r) => refusals.push(r));
    const watcher = await open(b, 'watch-outage', 'external');
    await watcher.subscribe({ topics: ['AgentAnnouncement', 'AgentState', 'AgentRemoved'] });
    await owner.announce(announcement('out-1', 'tab-outage'));
    // Under load: the owner streams states at 20 Hz through the whole outage.
    let seq = 0;
    const stream = setInterval(() => owner.publishStates([state('out-1', ++seq)]), 50);
    const received = collect(watcher, 'AgentState');
    await until(() => received.some((x) => x.id === 'out-1'), 5_000, 'states of out-1 on B before the outage');
    await redis.kill();
    await until(async () => (await fetch(`${a.url}/healthz`)).status === 503, 5_000, '/healthz of A to report Redis');
    const health = (await (await fetch(`${b.url}/healthz`)).json()) as { status: string; reason: string };
    expect(health.status).toBe('degraded');
    expect(health.reason).toMatch(/Redis at redis:\/\/127\.0\.0\.1:\d+\/? unreachable/);
    await expect(owner.announce(announcement('out-2', 'tab-outage'))).rejects.toThrow(/registry unavailable/);
    // The states streamed meanwhile are refused as such, and the publisher is told why.
    await until(() => refusals.some((r) => r.reason === 'unavailable'), 5_000, 'StatesRefused with reason unavailable');
    expect(refusals.find((r) => r.reason === 'unavailable')!.message).toMatch(/^registry unavailable: Redis at .* is unreachable/);
    // An advisory is relayed, not stored: A counts it published, but it never reaches B.
    const advisory = { issuedBy: 'svc', t: Date.now(), rpz: 50, hpz: 15, lookahead: 30, conflicts: [], resolutions: [], resuming: [] };
    const service = await open(a, 'svc-outage', 'service').catch(() => undefined);
    expect(service, 'Hello needs the registry: refused while Redis is away').toBeUndefined();
    a.cam.fanout.publishEvent('ConflictAdvisory', advisory);

    // Back (the append-only file kept the world): both hubs resubscribe, and B's subscriber is brought up to date.
    const resynced = nextEvent(watcher, 'AgentAnnouncement', (x) => x.id === 'out-1', 15_000);
    await redis.start();
    await until(async () => (await fetch(`${a.url}/healthz`)).status === 200 && (await fetch(`${b.url}/healthz`)).status === 200, 15_000, 'both hubs healthy again');
    expect((await resynced).ownerId).toBe('tab-outage');
    // The stream goes on across processes after the return (no crash, no stuck subscription).
    const resumedFrom = seq;
    await until(() => received.some((x) => x.id === 'out-1' && x.seq > resumedFrom), 10_000, 'states of out-1 on B after Redis returned');
    clearInterval(stream);
    expect((await b.cam.store.getAgent('out-1'))?.ownerId).toBe('tab-outage');
    // Events published while B was away are counted as missed once B hears from A again.
    await owner.announce(announcement('out-3', 'tab-outage'));
    await nextEvent(watcher, 'AgentAnnouncement', (x) => x.id === 'out-3');
    const metrics = await (await fetch(`${b.url}/metrics`)).text();
    expect(metrics).toMatch(/cam_redis_outages_total [1-9]/);
    expect(metrics).toMatch(/cam_backplane_missed_total\{channel="events"\} [1-9]/);
    expect(metrics).toMatch(/cam_backplane_resyncs_total [1-9]/);
    // The states the owner streamed into A while Redis was away were dropped, and counted.
    const metricsA = await (await fetch(`${a.url}/metrics`)).text();
    expect(metricsA).toMatch(/cam_redis_states_dropped_total [1-9]/);
    expect(metricsA).toMatch(/cam_rejected_messages_total\{reason="unavailable"\} [1-9]/);
  });
});
