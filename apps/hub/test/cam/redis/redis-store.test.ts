// The Redis store against a real redis-server: the WorldStore contract, as the memory store passes it.
import { afterAll, beforeAll } from 'vitest';
import { createClient } from 'redis';
import { DEFAULT_WORLD } from '@cam/protocol';
import { startRedis, type TestRedis } from '@cam/testing';
import { RedisWorldStore } from '../../../src/cam/redis-store';
import { worldStoreContract } from '../unit/support/store-contract';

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
