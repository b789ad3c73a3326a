// The owner cache across two real hub processes (the hub bin on one Redis): an owner flies an agent
// through hub A, whose cache learns the agent's owner; the same owner reclaims the agent on a new
// connection through hub B while its old connection on A keeps sending. A must stop accepting the old
// connection's states within the documented bound (the cache's 500 ms: a state sent more than that
// after the reclaim was answered is never delivered nor stored), tell it (StatesRefused, not-owner),
// and every subscriber, on A and on B, goes on with the new connection's states.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CamClient } from '@cam/client';
import type { AgentState, StatesRefused } from '@cam/protocol';
import { freePort, startRedis, until, type TestRedis } from '@cam/testing';
import { DEFAULT_OWNER_CACHE_MAX_AGE_MS } from '../../../src/cam/redis-owner-cache';
import { HubProcess } from './hub-processes';

const NEW_SEQ = 1_000_000;

function stateOf(seq: number, epoch?: number): AgentState {
  return { id: 'stale-1', seq, t: Date.now() / 1000, position: [seq % 1000, 0, 50], velocity: [1, 0, 0], attitude: [0, 0, 0], mode: 'hold', ...(epoch !== undefined ? { epoch } : {}) };
}

describe('a stale owner across two hub processes', () => {
  let redis: TestRedis;
  let a: HubProcess;
  let b: HubProcess;
  const clients: CamClient[] = [];
  const timers: ReturnType<typeof setInterval>[] = [];

  beforeAll(async () => {
    redis = await startRedis();
    a = new HubProcess('hubA', await freePort(), redis.url, 0);
    b = new HubProcess('hubB', await freePort(), redis.url, 0);
    await Promise.all([a.start(), b.start()]);
  }, 180_000);

  afterAll(async () => {
    for (const t of timers) clearInterval(t);
    await Promise.all(clients.map((c) => c.close().catch(() => {})));
    await Promise.all([a?.kill(), b?.kill()]);
    await redis?.stop();
  }, 30_000);

  async function client(hub: HubProcess, ownerId: string, ownerKind: 'tab' | 'external', ownerToken?: string, onOwnerToken?: (t: string) => void): Promise<CamClient> {
    const c = await CamClient.connect({
      url: `${hub.url}/hub`,
      ownerId,
      ownerKind,
      transport: 'WebSockets',
      logLevel: 'none',
      reconnect: false,
      ...(ownerToken ? { ownerToken } : {}),
      ...(onOwnerToken ? { onOwnerToken } : {}),
    });
    c.onError(() => {});
    clients.push(c);
    return c;
  }

  it('the old connection on A is refused within the bound once the owner reclaimed on B; subscribers on both get the new one', { timeout: 120_000 }, async () => {
    let token = '';
    const old = await client(a, 'pilot-stale', 'tab', undefined, (t) => (token = t));
    const { epoch } = await old.announce({ id: 'stale-1', type: 'quadrotor', ownerId: 'pilot-stale', ownerKind: 'tab', name: 'stale 1', state: stateOf(0) });
    const received = new Map<string, AgentState[]>();
    const viewers = new Map<string, CamClient>();
    for (const [name, hub] of [['A', a], ['B', b]] as const) {
      const viewer = await client(hub, `viewer-${name}`, 'external');
      viewers.set(name, viewer);
      const seen: AgentState[] = [];
      received.set(name, seen);
      viewer.on('AgentState', (s) => s.id === 'stale-1' && seen.push(s));
      await viewer.subscribe({ topics: ['AgentState'] });
    }
    // The old connection streams at 50 Hz; the call time of each state is kept.
    const sentAt = new Map<number, number>();
    let seq = 0;
    timers.push(
      setInterval(() => {
        sentAt.set(++seq, Date.now());
        old.publishStates([stateOf(seq)]);
      }, 20),
    );
    const refusals: StatesRefused[] = [];
    old.onStatesRefused((r) => refusals.push(r));
    await until(() => received.get('A')!.length > 20 && received.get('B')!.length > 20, 20_000, 'states of the old connection on A and B');
    const batchesBefore = await a.metric('cam_messages_in_total{topic="AgentStateBatch"}');
    const readsBefore = await a.metric('cam_redis_owner_reads_total');

    // The owner reclaims the agent on a new connection through B (epoch + 1) and flies it from there.
    const fresh = await client(b, 'pilot-stale', 'tab', token);
    const reclaimed = await fresh.announce({ id: 'stale-1', type: 'quadrotor', ownerId: 'pilot-stale', ownerKind: 'tab', name: 'stale 1', state: stateOf(NEW_SEQ) });
    const reclaimedAt = Date.now();
    expect(reclaimed.epoch).toBe(epoch + 1);
    let freshSeq = NEW_SEQ;
    timers.push(setInterval(() => fresh.publishStates([stateOf(++freshSeq, reclaimed.epoch)]), 20));

    await until(() => refusals.some((r) => r.reason === 'not-owner'), 10_000, 'StatesRefused (not-owner) on the old connection');
    // Past the bound, with the old connection still sending: nothing it sent after the bound got through.
    const bound = reclaimedAt + DEFAULT_OWNER_CACHE_MAX_AGE_MS;
    await until(() => Date.now() > bound + 1_000 && [...received.values()].every((seen) => seen.some((s) => s.seq > freshSeq - 20 && s.seq >= NEW_SEQ)), 20_000, 'the new connection’s states on A and B');
    for (const [name, seen] of received) {
      const late = seen.filter((s) => s.seq < NEW_SEQ && sentAt.get(s.seq)! > bound);
      expect(late.map((s) => s.seq), `old states sent after the bound, delivered on ${name}`).toEqual([]);
      expect(seen.some((s) => s.seq > NEW_SEQ), `the new connection's states on ${name}`).toBe(true);
    }
    // A checked the stream against its owner cache: most batches needed no read from Redis.
    const batches = (await a.metric('cam_messages_in_total{topic="AgentStateBatch"}')) - batchesBefore;
    const reads = (await a.metric('cam_redis_owner_reads_total')) - readsBefore;
    expect(batches).toBeGreaterThan(20);
    expect(reads).toBeLessThan(batches / 2);

    // The store holds the new connection's state: the old one's never landed over it.
    for (const t of timers) clearInterval(t);
    const viewer = viewers.get('B')!;
    await until(async () => ((await viewer.getSnapshot()).agents.find((x) => x.announcement.id === 'stale-1')?.state.seq ?? 0) >= NEW_SEQ, 5_000, 'the new state in the store');
    const stored = (await viewer.getSnapshot()).agents.find((x) => x.announcement.id === 'stale-1')!;
    expect(stored.epoch).toBe(reclaimed.epoch);
    expect(stored.announcement.ownerId).toBe('pilot-stale');
  });
});
