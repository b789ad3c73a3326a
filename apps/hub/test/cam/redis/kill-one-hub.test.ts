// SIGKILL one hub process of two, with real processes: Redis, hub A and hub B (B runs the embedded
// worker) and the cluster recipe's HAProxy front. Owners (@cam/client programs flying agents through
// an AgentLink) connect through the front, spread over both hubs by its balancing; one more owner
// sits on A alone and does not reconnect. After A dies: the owners on A reconnect through the front
// (to B) and keep their agents under higher epochs; B's session reaper takes A's sessions over, so
// the agent of the owner that never came back goes to the worker; every agent is in the world
// exactly once, flown by one owner, and no epoch went down.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CamClient } from '@cam/client';
import { LiveHost } from '@cam/services';
import { freePort, startRedis, until, type TestRedis } from '@cam/testing';
import { checkWorld, Front, HubProcess, settleWorld, type Seen } from './hub-processes';

const OWNERS = ['owner-1', 'owner-2', 'owner-3', 'owner-4'];

describe('SIGKILL one hub of two behind the front', () => {
  let redis: TestRedis;
  let a: HubProcess;
  let b: HubProcess;
  let front: Front;
  const clients: CamClient[] = [];
  const hosts: LiveHost[] = [];

  beforeAll(async () => {
    redis = await startRedis();
    a = new HubProcess('hub1', await freePort(), redis.url, 0);
    b = new HubProcess('hub2', await freePort(), redis.url, 1);
    await Promise.all([a.start(), b.start()]);
    front = await Front.start(await freePort(), [a, b]);
  }, 180_000);

  afterAll(async () => {
    for (const h of hosts) h.link.disconnect();
    await Promise.all(clients.map((c) => c.close().catch(() => {})));
    await Promise.all([a?.kill(), b?.kill()]);
    await front?.stop();
    await redis?.stop();
  }, 30_000);

  async function owner(url: string, ownerId: string, reconnect: boolean): Promise<LiveHost> {
    const client = await CamClient.connect({ url: `${url}/hub`, ownerId, ownerKind: 'service', transport: 'WebSockets', logLevel: 'none', reconnect, retryDelaysMs: [100, 250, 500, 1000] });
    clients.push(client);
    const live = await LiveHost.start({ client, ownerId, warn: () => {} });
    hosts.push(live);
    return live;
  }

  it('its owners reconnect through the front and keep their agents; the agents of one that does not go to the worker; nothing lost or doubly owned', { timeout: 120_000 }, async () => {
    const expected = new Map<string, string>();
    const owners: LiveHost[] = [];
    for (const [i, id] of OWNERS.entries()) {
      const live = await owner(front.url, id, true);
      owners.push(live);
      for (const n of [1, 2]) {
        await live.spawn({ id: `${id}-agent-${n}`, type: 'quadrotor', position: [i * 100, n * 100, 50], velocity: [2, 0, 0], mode: 'hold' }, `${id} ${n}`);
        expected.set(`${id}-agent-${n}`, id);
      }
    }
    const leaver = await owner(a.url, 'leaver', false);
    await leaver.spawn({ id: 'leaver-agent', type: 'quadrotor', position: [0, -100, 50], velocity: [2, 0, 0], mode: 'hold' }, 'leaver');
    expected.set('leaver-agent', 'leaver');
    // The front balanced the owners over both hubs (A also holds the leaver).
    const onA = await a.metric('cam_connections{owner_kind="service"}');
    const onB = await b.metric('cam_connections{owner_kind="service"}');
    expect(onA).toBeGreaterThanOrEqual(2);
    expect(onB).toBeGreaterThanOrEqual(1);
    expect(onA + onB).toBe(OWNERS.length + 1);

    const viewer = await CamClient.connect({ url: `${b.url}/hub`, ownerId: 'viewer', ownerKind: 'external', logLevel: 'none' });
    clients.push(viewer);
    let seen: Map<string, Seen> = checkWorld(await viewer.getSnapshot(), expected, owners.concat(leaver), new Set(), new Map());
    const epochsBefore = new Map([...seen].map(([id, s]) => [id, s.epoch]));

    await a.kill();
    leaver.link.disconnect();
    const gone = new Set(['leaver']);
    // Bounded: A's heartbeat lapses (5 s), B's next sweep reaps its sessions, the grace period (0.5 s) runs out.
    seen = await settleWorld(() => viewer.getSnapshot().catch(() => undefined), expected, owners, gone, seen, 40_000, 'the world to settle after hub A died');
    const snap = await viewer.getSnapshot();
    // Those that were on A came back on B (the only hub left) under a new epoch; the others kept theirs.
    const reannounced = [...seen].filter(([id, s]) => id !== 'leaver-agent' && s.epoch > epochsBefore.get(id)!);
    expect(reannounced.length).toBe(2 * (onA - 1));
    expect(await b.metric('cam_connections{owner_kind="service"}')).toBe(OWNERS.length);
    const adopted = snap.agents.find((x) => x.announcement.id === 'leaver-agent')!;
    expect(adopted.epoch).toBe(epochsBefore.get('leaver-agent')! + 1);
    expect(await b.metric('cam_redis_reaped_sessions_total')).toBeGreaterThanOrEqual(onA);
    // The owners fly on: states of each of their agents keep arriving in the store after the fault.
    const t0 = new Map(snap.agents.map((x) => [x.announcement.id, x.state.t]));
    await until(async () => (await viewer.getSnapshot()).agents.every((x) => x.state.t > t0.get(x.announcement.id)!), 15_000, 'new states of every agent');
  });
});
