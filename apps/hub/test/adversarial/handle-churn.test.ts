// A client that announces and removes agents with fresh ids in a loop never holds more than a few
// live agents (its quota is never reached), yet on a hub that never takes a handle back it grows the
// handle table, the spatial index, every region subscriber's per-handle arrays and every compact
// subscriber's handle -> id table without bound. Against a real hub over real sockets with the
// official client (through @cam/client): the handles in use, the highest handle and those arrays stay
// within the live agents plus what the reuse delay holds. The hub's CAM clock is a test clock, moved
// by the test as the churn goes, so the reuse delay passes without waiting for it.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient, StateFrame } from '@cam/client';
import type { Region } from '@cam/protocol';
import { ManualClock } from '../../src/signalr/clock';
import { HANDLE_REUSE_DELAY_MS } from '../../src/cam/handles';
import { FLUSH_MS } from '../../src/cam/region-delivery';
import type { RunningHub } from '../../src/server';
import { announcement, connect, startCamHub, state, until } from '../cam/helpers';

const AGENTS = 5_000;
/** Loops announcing and removing at once: at most this many agents are live. */
const LANES = 4;
/** Hub time each announce-remove cycle takes (of any lane). */
const STEP_MS = HANDLE_REUSE_DELAY_MS / 200;
/** Handles released within one reuse delay, at most: one per cycle. */
const COOLING = HANDLE_REUSE_DELAY_MS / STEP_MS + 1;
const BOX: Region = { kind: 'box', min: [-1_000, -1_000, 0], max: [1_000, 1_000, 400] };

let hub: RunningHub;
let clock: ManualClock;
const clients: CamClient[] = [];

beforeAll(async () => {
  clock = new ManualClock();
  hub = await startCamHub({ cam: { clock } });
});
afterAll(async () => {
  for (const c of clients) await c.close().catch(() => undefined);
  await hub.close();
});

describe('announce and remove in a loop', () => {
  it('keeps handles, the index, region delivery and the subscribers’ handle tables bounded by the live agents and the reuse delay', async () => {
    const region = await connect(hub, 'churn-region', 'external', { protocol: 'messagepack' });
    const world = await connect(hub, 'churn-world', 'external');
    const churner = await connect(hub, 'churner', 'tab');
    clients.push(region, world, churner);
    const unknown = { region: 0, world: 0 };
    const framed = { region: 0, world: 0 };
    const count = (client: CamClient, key: 'region' | 'world') =>
      client.onStateFrame((f: StateFrame) => {
        for (let i = 0; i < f.count; i++) {
          framed[key]++;
          if (f.idOf(i) === undefined) unknown[key]++;
        }
      });
    count(region, 'region');
    count(world, 'world');
    const removedSeen = { region: 0, world: 0 };
    region.on('AgentRemoved', () => removedSeen.region++);
    world.on('AgentRemoved', () => removedSeen.world++);
    await region.subscribe({ topics: ['AgentAnnouncement', 'AgentRemoved', 'AgentState'], encoding: 'compact', region: BOX });
    await world.subscribe({ topics: ['AgentAnnouncement', 'AgentRemoved', 'AgentState'], encoding: 'compact' });

    const handles = hub.cam.localFanout.handles;
    let live = 0;
    let maxLive = 0;
    let maxHeld = 0;
    const lane = async (k: number) => {
      for (let i = k; i < AGENTS; i += LANES) {
        const id = `churn-${i}`;
        await churner.announce(announcement(id, 'churner'));
        maxLive = Math.max(maxLive, ++live);
        maxHeld = Math.max(maxHeld, handles.size);
        // Sent before the removal on the same connection, so the hub takes it in while the agent lives.
        churner.publishState(state(id, 1, [(i % 100) * 10 - 500, 0, 50]));
        // Now and then the hub has taken the state in (calls of a connection run in order) before the
        // clock moves, so a region flush sends it while its agent lives.
        if (i % 10 === 0) await churner.hubTime();
        // A step of hub time per cycle; region flushes fall due on the way.
        clock.advance(STEP_MS);
        await churner.removeAgent({ id, reason: 'removed' });
        live--;
      }
    };
    await Promise.all(Array.from({ length: LANES }, (_, k) => lane(k)));
    clock.advance(FLUSH_MS);

    expect(maxLive).toBeLessThanOrEqual(LANES);
    // The highest handle given: the live agents plus those cooling off, never one per id seen.
    expect(handles.end - 1).toBeLessThanOrEqual(LANES + COOLING);
    expect(handles.size).toBe(0);
    expect(maxHeld).toBeLessThanOrEqual(LANES);
    // Per-handle arrays never grew past their first size (1,024 handles).
    expect(hub.cam.localFanout.index.capacity).toBe(1_024);
    expect(hub.cam.localFanout.regions.capacity).toBeLessThanOrEqual(1_024);

    // The subscribers saw every removal, and forgot every handle of a removed agent.
    await until(() => removedSeen.region === AGENTS && removedSeen.world === AGENTS, 30_000, 'every AgentRemoved at both subscribers');
    expect(region.frames.size).toBe(0);
    expect(world.frames.size).toBe(0);
    // Every state that reached them was named; some did (each agent had one state while it lived).
    expect(framed.world).toBe(AGENTS);
    expect(framed.region).toBeGreaterThan(0);
    expect(unknown).toEqual({ region: 0, world: 0 });
  }, 120_000);
});
