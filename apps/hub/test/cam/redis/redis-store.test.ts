// The Redis store against a real redis-server: the WorldStore contract, as the memory store passes it.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { createClient } from 'redis';
import { DEFAULT_WORLD } from '@cam/protocol';
import { startRedis, type TestRedis } from '@cam/testing';
import { RedisWorldStore } from '../../../src/cam/redis-store';
import { worldStoreContract } from '../unit/support/store-contract';
import { announcement } from '../unit/support/samples';

let redis: TestRedis;
let client: ReturnType<typeof createClient>;
let n = 0;
beforeAll(async () => {
  redis = await startRedis();
  client = createClient({ url: redis.url });
  await client.connect();
});
afterAll(async () => {
  client?.destroy();
  await redis?.stop();
});

// Each test gets a prefix of its own on the one server: an empty world.
worldStoreContract(async (clock) => {
  const store = new RedisWorldStore(DEFAULT_WORLD, client, { processId: 'p1', prefix: `t${++n}:`, clock });
  return { store, close: () => store.close() };
});

describe('Redis store: counting agents for /metrics', () => {
  it('counts owner kinds over more agents than one script call reads', async () => {
    const store = new RedisWorldStore(DEFAULT_WORLD, client, { processId: 'p1', prefix: `t${++n}:` });
    const claims = [];
    for (let i = 0; i < 2_500; i++) {
      const kind = i % 5 === 0 ? 'worker' : 'tab';
      claims.push(store.claimAgent(announcement(`k-${i}`, `${kind}-owner`, kind), { ownerId: `${kind}-owner`, ownerKind: kind, connectionId: `c-${kind}` }));
    }
    await Promise.all(claims);
    expect(await store.countAgentsByOwnerKind()).toEqual({ tab: 2_000, worker: 500 });
    await store.close();
  });
});
