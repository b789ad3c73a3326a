// A hub process of its own for the backplane tests: /diag on a free loopback port with the Redis
// backplane of BACKPLANE_REDIS_URL. Prints one JSON line `{"url": ...}` once it listens; the test
// kills it with SIGKILL.
import { startHub } from '../../src/server';
import { RedisBackplane } from '../../src/signalr/backplane';

const url = process.env.BACKPLANE_REDIS_URL;
if (!url) {
  console.error('BACKPLANE_REDIS_URL must be set.');
  process.exit(2);
}
const backplane = new RedisBackplane({ url });
await backplane.ready;
const hub = await startHub({ port: 0, host: '127.0.0.1', diag: true, signalr: { backplane }, webRoot: '/nonexistent' });
process.stdout.write(JSON.stringify({ url: hub.url }) + '\n');
