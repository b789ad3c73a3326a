// Seeded interleavings of faults on real processes: Redis (append-only), hub A, hub B (with the
// embedded worker) and the HAProxy front; owners fly agents through AgentLinks, reaching the front
// over a TCP proxy that can cut their sockets (one resumes by stateful reconnect, the others reconnect in full). A seeded schedule draws, step by step, one of: SIGKILL
// hub A, start it again, restart Redis, cut every owner's socket (they reconnect through the front,
// landing on either hub). After each step, once the world has settled (bounded wait), it is checked:
// no agent lost, none unowned or flown by two owners, each owned by its owner under the epoch its owner
// flies it with, no epoch lower than before. A failing seed names its schedule; pin it here.
import { afterAll, beforeAll, describe, it } from 'vitest';
import type { WorldSnapshot } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { LiveHost } from '@cam/services';
import { freePort, rng, startRedis, until, type TestRedis } from '@cam/testing';
import { TcpProxy } from '../helpers';
import { checkWorld, Front, healthy, HubProcess, settleWorld, type Seen } from './hub-processes';

type Step = 'kill A' | 'start A' | 'restart Redis' | 'cut owners';

// 3: cut owners, kill A, restart Redis, start A. 7: kill A, start A, cut owners, cut owners.
const SEEDS = [3, 7];
const STEPS = 4;
const OWNERS = ['owner-1', 'owner-2', 'owner-3'];

/** The schedule of a seed: each step drawn among those that make sense with A up or down. */
function schedule(seed: number): Step[] {
  const random = rng(seed);
  const steps: Step[] = [];
  let aUp = true;
  for (let i = 0; i < STEPS; i++) {
    const choices: Step[] = [aUp ? 'kill A' : 'start A', 'restart Redis', 'cut owners'];
    const step = choices[Math.floor(random() * choices.length)]!;
    if (step === 'kill A') aUp = false;
    if (step === 'start A') aUp = true;
    steps.push(step);
  }
  return steps;
}

for (const seed of SEEDS) {
  const steps = schedule(seed);
  describe(`seed ${seed}: ${steps.join(', ')}`, () => {
    let redis: TestRedis;
    let a: HubProcess;
    let b: HubProcess;
    let front: Front;
    let proxy: TcpProxy;
    const clients: CamClient[] = [];
    const owners: LiveHost[] = [];

    beforeAll(async () => {
      redis = await startRedis({ appendonly: true });
      a = new HubProcess('hub1', await freePort(), redis.url, 0);
      b = new HubProcess('hub2', await freePort(), redis.url, 1);
      await Promise.all([a.start(), b.start()]);
      front = await Front.start(await freePort(), [a, b]);
      proxy = await TcpProxy.start(front.port);
    }, 180_000);

    afterAll(async () => {
      for (const o of owners) o.link.disconnect();
      await Promise.all(clients.map((c) => c.close().catch(() => {})));
      await proxy?.close();
      await Promise.all([a?.kill(), b?.kill()]);
      await front?.stop();
      await redis?.stop();
    }, 30_000);

    it('after every step no agent is lost, unowned or doubly owned, and epochs only grow', { timeout: 150_000 }, async () => {
      const expected = new Map<string, string>();
      for (const [i, id] of OWNERS.entries()) {
        // The first owner resumes a cut socket by stateful reconnect (the same connection, on the same hub);
        // the others reconnect in full (a new connection: Hello with the owner token, balanced anew by the front).
        const client = await CamClient.connect({ url: `${proxy.url}/hub`, ownerId: id, ownerKind: 'service', transport: 'WebSockets', statefulReconnect: i === 0, logLevel: 'none', retryDelaysMs: [100, 250, 500, 1000] });
        clients.push(client);
        const live = await LiveHost.start({ client, ownerId: id, warn: () => {} });
        owners.push(live);
        for (const n of [1, 2]) {
          await live.spawn({ id: `${id}-agent-${n}`, type: 'quadrotor', position: [i * 100, n * 100, 50], velocity: [1, 0, 0], mode: 'hold' }, `${id} ${n}`);
          expected.set(`${id}-agent-${n}`, id);
        }
      }
      // The viewer stays on B, which no step stops.
      const viewer = await CamClient.connect({ url: `${b.url}/hub`, ownerId: 'viewer', ownerKind: 'external', logLevel: 'none', retryDelaysMs: [100, 250, 500, 1000] });
      clients.push(viewer);
      const none = new Set<string>();
      let seen: Map<string, Seen> = checkWorld(await viewer.getSnapshot(), expected, owners, none, new Map());

      const snapshot = async (): Promise<WorldSnapshot | undefined> => {
        if (viewer.status !== 'connected') return undefined;
        return viewer.getSnapshot().catch(() => undefined);
      };
      for (const [i, step] of steps.entries()) {
        if (step === 'kill A') {
          // Wait for the fault to take effect: B reaps the sessions A had (its owners'), then the world settles.
          const onA = await a.metric('cam_connections{owner_kind="service"}');
          const reaped = await b.metric('cam_redis_reaped_sessions_total');
          await a.kill();
          await until(async () => (await b.metric('cam_redis_reaped_sessions_total')) >= reaped + onA, 30_000, `B to reap the ${onA} sessions of A`, { everyMs: 100 });
        } else if (step === 'start A') await a.start();
        else if (step === 'restart Redis') {
          // SIGTERM: Redis flushes its append-only file, as a restart would (SIGKILL may lose its last second by design).
          await redis.kill('SIGTERM');
          await redis.start();
          await until(() => healthy(b.url), 20_000, 'hub B healthy again after Redis came back');
        } else proxy.cut();
        seen = await settleWorld(snapshot, expected, owners, none, seen, 40_000, `the world to settle after step ${i + 1} (${step})`);
      }
    });
  });
}
