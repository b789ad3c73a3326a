// Handles across hub processes: each hub numbers agents under its own handleSpace, so an agent
// announced and removed through hub A takes and lets go of a handle on hub B too, from the events B
// receives over Redis. A client churning fresh ids on A grows nothing on B; B's compact subscribers
// (region and whole world) attribute every state to its agent while B gives handles again. Two hubs in
// one test process over a real Redis; B's CAM clock is a test clock, moved as the churn goes.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient, StateFrame } from '@cam/client';
import type { Region } from '@cam/protocol';
import { startRedis, type TestRedis } from '@cam/testing';
import { ManualClock } from '../../../src/signalr/clock';
import { HANDLE_REUSE_DELAY_MS } from '../../../src/cam/handles';
import { FLUSH_MS } from '../../../src/cam/region-delivery';
import type { RunningHub } from '../../../src/server';
import { announcement, connect, startCamHub, state, until } from '../helpers';

const AGENTS = 300;
/** B's hub time per announce-remove cycle on A. */
const STEP_MS = HANDLE_REUSE_DELAY_MS / 20;
const BOX: Region = { kind: 'box', min: [-1_000, -1_000, 0], max: [1_000, 1_000, 400] };

describe('handles on a hub whose agents come and go on another', () => {
  let redis: TestRedis;
  let a: RunningHub;
  let b: RunningHub;
  let clockB: ManualClock;
  const clients: CamClient[] = [];

  beforeAll(async () => {
    redis = await startRedis();
    a = await startCamHub({ redis: { url: redis.url, stateWriteMs: 50 } });
    clockB = new ManualClock();
    b = await startCamHub({ redis: { url: redis.url, stateWriteMs: 50 }, cam: { clock: clockB } });
  });
  afterAll(async () => {
    await Promise.all(clients.map((c) => c.close().catch(() => {})));
    await Promise.all([a?.close(), b?.close()]);
    await redis?.stop();
  });

  it('lets each removed agent’s handle go on B, gives it again after the delay, and B’s compact subscribers name every state rightly', async () => {
    const region = await connect(b, 'xh-region', 'external', { protocol: 'messagepack' });
    const world = await connect(b, 'xh-world', 'external');
    const churner = await connect(a, 'xh-churner', 'tab');
    clients.push(region, world, churner);
    const wrong: string[] = [];
    const named = { region: 0, world: 0 };
    const check = (client: CamClient, key: 'region' | 'world') =>
      client.onStateFrame((f: StateFrame) => {
        for (let i = 0; i < f.count; i++) {
          // Each agent's state says which agent it is: x = its number.
          const id = f.idOf(i);
          if (id !== `xh-${Math.round(f.position[3 * i])}`) wrong.push(`${key}: handle ${f.handle[i]} named ${id}, state of xh-${Math.round(f.position[3 * i])}`);
          else named[key]++;
        }
      });
    check(region, 'region');
    check(world, 'world');
    let removedOnB = 0;
    world.on('AgentRemoved', () => removedOnB++);
    const topics = ['AgentAnnouncement', 'AgentRemoved', 'AgentState'] as const;
    await region.subscribe({ topics: [...topics], encoding: 'compact', region: BOX });
    await world.subscribe({ topics: [...topics], encoding: 'compact' });

    const handlesB = b.cam.localFanout.handles;
    for (let i = 0; i < AGENTS; i++) {
      const id = `xh-${i}`;
      await churner.announce(announcement(id, 'xh-churner'));
      churner.publishState(state(id, 1, [i, 0, 50]));
      // Now and then B has the state (and flushes it to its region subscriber) before the removal.
      if (i % 10 === 0) {
        await until(() => b.cam.localFanout.index.states[handlesB.get(id) ?? 0]?.seq === 1, 10_000, `${id}'s state on B`);
        clockB.advance(FLUSH_MS);
      }
      await churner.removeAgent({ id, reason: 'removed' });
      clockB.advance(STEP_MS);
    }
    await until(() => removedOnB === AGENTS, 15_000, 'every AgentRemoved on B');

    expect(wrong).toEqual([]);
    expect(named.region).toBeGreaterThan(0);
    expect([handlesB.size, b.cam.localFanout.index.size]).toEqual([0, 0]);
    // Handles were given again: far fewer than one per id (B's events lag A's calls a little, hence twice the delay's share).
    expect(handlesB.end - 1).toBeLessThanOrEqual(2 * (HANDLE_REUSE_DELAY_MS / STEP_MS) + 4);
    expect([region.frames.size, world.frames.size]).toEqual([0, 0]);
  }, 60_000);
});
