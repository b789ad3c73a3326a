// Two Redis stores on two connections (two hub processes, as Redis sees them) racing on one world:
// claims, hand-overs and epochs are decided by Redis alone, so no interleaving gives an agent two
// owners or one epoch twice.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { createClient } from 'redis';
import { DEFAULT_WORLD } from '@cam/protocol';
import { rng, startRedis, type TestRedis } from '@cam/testing';
import { RedisWorldStore } from '../../../src/cam/redis-store';
import type { OwnerRef } from '../../../src/cam/store';
import { announcement, state } from '../unit/support/samples';

let redis: TestRedis;
const clients: { destroy(): void }[] = [];
let n = 0;

beforeAll(async () => {
  redis = await startRedis();
});
afterAll(async () => {
  for (const c of clients) c.destroy();
  await redis?.stop();
});

/** Two stores of one world, each on its own connection. */
async function pair(): Promise<[RedisWorldStore, RedisWorldStore]> {
  const prefix = `race${++n}:`;
  const make = async (processId: string) => {
    const client = createClient({ url: redis.url });
    await client.connect();
    clients.push(client);
    return new RedisWorldStore(DEFAULT_WORLD, client, { processId, prefix });
  };
  return [await make('A'), await make('B')];
}

const owner = (ownerId: string, connectionId: string, ownerKind: OwnerRef['ownerKind'] = 'tab'): OwnerRef => ({ ownerId, ownerKind, connectionId });

describe('two processes on one Redis', () => {
  it('a claim raced by two owners is won by exactly one, and the loser is told who holds it', async () => {
    const [a, b] = await pair();
    const ids = Array.from({ length: 40 }, (_, i) => `agent-${i}`);
    const results = await Promise.all(
      ids.flatMap((id) => [a.claimAgent(announcement(id, 'tab-a'), owner('tab-a', 'ca')), b.claimAgent(announcement(id, 'tab-b'), owner('tab-b', 'cb'))]),
    );
    for (let i = 0; i < ids.length; i++) {
      const [ra, rb] = [results[2 * i], results[2 * i + 1]];
      expect([ra.ok, rb.ok].filter(Boolean)).toHaveLength(1);
      const loser = ra.ok ? rb : ra;
      const winner = ra.ok ? 'tab-a' : 'tab-b';
      expect(loser).toMatchObject({ ok: false, current: { ownerId: winner, epoch: 1 } });
    }
    const held = (await a.agentsOfConnection('ca')).length + (await b.agentsOfConnection('cb')).length;
    expect(held).toBe(ids.length);
    await Promise.all([a.close(), b.close()]);
  });

  it('a hand-over decided by both processes on the same record happens once', async () => {
    const [a, b] = await pair();
    await a.claimAgent(announcement('x', 'tab-a'), owner('tab-a', 'ca'));
    const seen = (await b.getAgent('x'))!;
    const expected = { connectionId: seen.connectionId, epoch: seen.epoch };
    const [ta, tb] = await Promise.all([
      a.transferAgent('x', owner('w-1', 'cw1', 'worker'), expected),
      b.transferAgent('x', owner('w-2', 'cw2', 'worker'), expected),
    ]);
    expect([ta, tb].filter(Boolean)).toHaveLength(1);
    const now = (await a.getAgent('x'))!;
    expect(now.epoch).toBe(2);
    expect(now.connectionId).toBe((ta ?? tb)!.connectionId);
    expect((await a.agentsOfConnection('cw1')).length + (await b.agentsOfConnection('cw2')).length).toBe(1);
    await Promise.all([a.close(), b.close()]);
  });

  it("a state accepted from the old owner is never written over the new owner's record", async () => {
    const [a, b] = await pair();
    await a.claimAgent(announcement('x', 'tab-a'), owner('tab-a', 'ca'));
    expect((await a.applyStates([state('x', 5)], owner('tab-a', 'ca'))).accepted).toHaveLength(1);
    // Before A writes its coalesced state, B hands the agent to a worker, which publishes its own.
    const moved = await b.transferAgent('x', owner('w-1', 'cw', 'worker'));
    expect(moved?.epoch).toBe(2);
    await b.applyStates([state('x', 9, { epoch: 2 })], owner('w-1', 'cw', 'worker'));
    await b.flushStates();
    await a.flushStates();
    expect((await b.getAgent('x'))!.state.seq).toBe(9);
    expect(a.statesWritten).toBe(0);
    await Promise.all([a.close(), b.close()]);
  });

  it('seeded interleavings of claims, reclaims and hand-overs: one owner per agent, epochs only grow, granted once', async () => {
    for (const seed of [1, 2, 3]) {
      const [a, b] = await pair();
      const random = rng(seed);
      const pick = <T>(xs: readonly T[]) => xs[Math.floor(random() * xs.length)];
      const ids = ['a1', 'a2', 'a3', 'a4'];
      const owners = [owner('tab-a', 'ca1'), owner('tab-a', 'ca2'), owner('tab-b', 'cb1'), owner('w-1', 'cw1', 'worker'), owner('w-2', 'cw2', 'worker')];
      /** agentId -> epochs granted by a successful claim or transfer (with the connection it went to). */
      const granted = new Map<string, Map<number, string>>();
      const grant = (id: string, epoch: number, connectionId: string) => {
        let epochs = granted.get(id);
        if (!epochs) granted.set(id, (epochs = new Map()));
        const before = epochs.get(epoch);
        // The same epoch twice only for a re-announce on the same connection (which keeps it).
        if (before !== undefined) expect(before).toBe(connectionId);
        epochs.set(epoch, connectionId);
      };
      for (let round = 0; round < 30; round++) {
        const ops = Array.from({ length: 6 }, async () => {
          const store = random() < 0.5 ? a : b;
          const id = pick(ids);
          const who = pick(owners);
          if (random() < 0.5) {
            const result = await store.claimAgent(announcement(id, who.ownerId, who.ownerKind), who);
            if (result.ok) grant(id, result.record.epoch, who.connectionId);
          } else {
            const seen = await store.getAgent(id);
            if (!seen) return;
            const moved = await store.transferAgent(id, who, { connectionId: seen.connectionId, epoch: seen.epoch });
            if (moved) {
              expect(moved.epoch).toBe(seen.epoch + 1);
              grant(id, moved.epoch, who.connectionId);
            }
          }
        });
        await Promise.all(ops);
      }
      // Every agent is on exactly one connection's index, the one its record names, at the highest epoch granted.
      for (const id of ids) {
        const record = await a.getAgent(id);
        if (!record) continue;
        const holders = [];
        for (const o of owners) if ((await b.agentsOfConnection(o.connectionId)).some((r) => r.announcement.id === id)) holders.push(o.connectionId);
        expect(holders, `seed ${seed}, ${id}`).toEqual([record.connectionId]);
        expect(record.epoch).toBe(Math.max(...granted.get(id)!.keys()));
      }
      await Promise.all([a.close(), b.close()]);
    }
  });
});
