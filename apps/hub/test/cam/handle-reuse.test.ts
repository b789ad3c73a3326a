// A removed agent's handle goes to another agent once the reuse delay has passed, and compact
// subscribers attribute every state to the right agent: against a real hub over real sockets, with
// the official client (through @cam/client) on both hub protocols, a region subscriber and one of the
// whole world. The hub's CAM clock is a test clock: the delay passes when the test moves it.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient, StateFrame } from '@cam/client';
import type { Region } from '@cam/protocol';
import { ManualClock } from '../../src/signalr/clock';
import { HANDLE_REUSE_DELAY_MS } from '../../src/cam/handles';
import { FLUSH_MS } from '../../src/cam/region-delivery';
import type { RunningHub } from '../../src/server';
import { announcement, connect, nextEvent, startCamHub, state, until } from './helpers';

const BOX: Region = { kind: 'box', min: [-1_000, -1_000, 0], max: [1_000, 1_000, 400] };

type Logged = { kind: 'announced'; id: string; handle: number } | { kind: 'removed'; id: string } | { kind: 'state'; handle: number; id: string | undefined; seq: number };

/** Everything a compact subscriber is told, in the order its handlers see it. */
function record(client: CamClient): Logged[] {
  const log: Logged[] = [];
  client.on('AgentAnnouncement', (a) => log.push({ kind: 'announced', id: a.id, handle: a.handle! }));
  client.on('AgentRemoved', (r) => log.push({ kind: 'removed', id: r.id }));
  client.onStateFrame((f: StateFrame) => {
    for (let i = 0; i < f.count; i++) log.push({ kind: 'state', handle: f.handle[i], id: f.idOf(i), seq: f.seq[i] });
  });
  return log;
}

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

/** Waits until `done`, moving the hub clock a flush at a time (region messages leave on it). */
async function flushUntil(done: () => boolean, what: string): Promise<void> {
  await until(
    () => {
      if (done()) return true;
      clock.advance(FLUSH_MS);
      return false;
    },
    10_000,
    what,
  );
}

describe('a removed agent’s handle given again', () => {
  it('goes to the next agent announced after the delay, and compact subscribers (region and whole world) attribute its states to it, never to the removed one', async () => {
    const region = await connect(hub, 'reuse-region', 'external', { protocol: 'messagepack' });
    const world = await connect(hub, 'reuse-world', 'external');
    const pub = await connect(hub, 'reuse-pub', 'tab');
    clients.push(region, world, pub);
    const logs = { region: record(region), world: record(world) };
    const topics = ['AgentAnnouncement', 'AgentRemoved', 'AgentState'] as const;
    await region.subscribe({ topics: [...topics], encoding: 'compact', region: BOX });
    await world.subscribe({ topics: [...topics], encoding: 'compact' });
    const hasState = (log: Logged[], id: string, seq: number) => log.some((e) => e.kind === 'state' && e.id === id && e.seq === seq);

    const announcedA = nextEvent(world, 'AgentAnnouncement', (a) => a.id === 'reuse-a');
    await pub.announce(announcement('reuse-a', 'reuse-pub'));
    const handleA = (await announcedA).handle!;
    pub.publishState(state('reuse-a', 1));
    await flushUntil(() => hasState(logs.region, 'reuse-a', 1) && hasState(logs.world, 'reuse-a', 1), 'A’s state at both subscribers');

    // Removed: both forget the handle.
    await pub.removeAgent({ id: 'reuse-a', reason: 'removed' });
    await until(() => logs.region.some((e) => e.kind === 'removed') && logs.world.some((e) => e.kind === 'removed'), 5_000, 'AgentRemoved at both');
    expect(region.frames.idOf(handleA)).toBeUndefined();
    expect(world.frames.idOf(handleA)).toBeUndefined();

    // Within the delay a new agent gets a handle never given before.
    await pub.announce(announcement('reuse-early', 'reuse-pub'));
    expect(hub.cam.localFanout.handles.get('reuse-early')).not.toBe(handleA);
    await pub.removeAgent({ id: 'reuse-early', reason: 'removed' });

    // After it, the next announced agent gets A's handle (the oldest released).
    clock.advance(HANDLE_REUSE_DELAY_MS);
    const announcedB = nextEvent(region, 'AgentAnnouncement', (a) => a.id === 'reuse-b');
    await pub.announce(announcement('reuse-b', 'reuse-pub'));
    expect((await announcedB).handle).toBe(handleA);
    for (let seq = 2; seq <= 4; seq++) pub.publishState(state('reuse-b', seq));
    await flushUntil(() => hasState(logs.region, 'reuse-b', 4) && hasState(logs.world, 'reuse-b', 4), 'B’s states at both subscribers');
    expect(region.frames.idOf(handleA)).toBe('reuse-b');
    expect(world.frames.idOf(handleA)).toBe('reuse-b');

    for (const [name, log] of Object.entries(logs)) {
      const removedA = log.findIndex((e) => e.kind === 'removed' && e.id === 'reuse-a');
      const announcedAt = log.findIndex((e) => e.kind === 'announced' && e.id === 'reuse-b');
      expect(removedA, name).toBeGreaterThan(0);
      expect(announcedAt, name).toBeGreaterThan(removedA);
      log.forEach((e, i) => {
        if (e.kind !== 'state') return;
        // Every state is named, by the agent that had the handle at that point of the stream.
        expect(e.id, `${name}: state ${i} (handle ${e.handle}, seq ${e.seq})`).toBeDefined();
        if (e.handle === handleA) expect(e.id, `${name}: state ${i}`).toBe(i < removedA ? 'reuse-a' : 'reuse-b');
        // Nothing names the handle between A's removal and B's announcement; no state of A after its removal.
        if (e.handle === handleA) expect(i < removedA || i > announcedAt, `${name}: state ${i}`).toBe(true);
        if (e.id === 'reuse-a') expect(i, name).toBeLessThan(removedA);
      });
      expect(log.filter((e) => e.kind === 'state' && e.id === 'reuse-b').map((e) => (e as { seq: number }).seq).at(-1), name).toBe(4);
    }

    // A later subscriber's snapshot names B by the handle, and not A.
    const late = await connect(hub, 'reuse-late', 'external');
    clients.push(late);
    const snapshot = await late.subscribe({ topics: [...topics], encoding: 'compact' });
    expect(snapshot.agents.map((a) => [a.announcement.id, a.handle])).toEqual([['reuse-b', handleA]]);
    expect(late.frames.idOf(handleA)).toBe('reuse-b');
  });
});
