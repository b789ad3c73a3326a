import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import type { AdoptAgents } from '@cam/protocol';
import { RawCamSocket, announcement, connect, startCamHub, state, until, within } from './helpers';

// GET /metrics: Prometheus text with the named CAM series.

function sample(text: string, series: string): number | undefined {
  const line = text.split('\n').find((l) => l.startsWith(`${series} `));
  return line === undefined ? undefined : Number(line.slice(series.length + 1));
}

async function scrape(hub: RunningHub): Promise<string> {
  return (await fetch(`${hub.url}/metrics`)).text();
}

async function metric(hub: RunningHub, series: string): Promise<number | undefined> {
  return sample(await scrape(hub), series);
}

/** Polls the exposition until `series` has `value`, within `ms`. */
async function untilMetric(hub: RunningHub, series: string, value: number, ms = 5_000): Promise<void> {
  const deadline = Date.now() + ms;
  let got: number | undefined;
  while ((got = await metric(hub, series)) !== value) {
    if (Date.now() > deadline) throw new Error(`timed out after ${ms} ms waiting for ${series} = ${value} (it is ${got})`);
    await new Promise((r) => setTimeout(r, 20));
  }
}

describe('metrics', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('exposes connections, agents by owner kind, messages in/out by topic, rejections by reason and queue drops', async () => {
    const owner = await connect(hub, 'tab-m1');
    const watcher = await connect(hub, 'tab-m2');
    const worker = await connect(hub, 'worker-m', 'worker', { capacity: 50 });
    await watcher.subscribe({ topics: ['AgentState'] });
    const got: number[] = [];
    watcher.on('AgentState', (s) => got.push(s.seq));
    await owner.announce(announcement('m-1', 'tab-m1'));
    owner.publishStates([state('m-1', 1)]);
    await until(() => got.length === 1, 5_000, 'the state');
    await expect(watcher.removeAgent({ id: 'm-1', reason: 'removed' })).rejects.toThrow(/not by 'tab-m2'/);

    const res = await fetch(`${hub.url}/metrics`);
    expect(res.status).toBe(200);
    expect(res.headers.get('content-type')).toContain('text/plain');
    const text = await res.text();
    expect(sample(text, 'cam_connections{owner_kind="tab"}')).toBe(2);
    expect(sample(text, 'cam_connections{owner_kind="worker"}')).toBe(1);
    expect(sample(text, 'cam_agents{owner_kind="tab"}')).toBe(1);
    expect(sample(text, 'cam_agents{owner_kind="worker"}')).toBe(0);
    expect(sample(text, 'cam_messages_in_total{topic="AgentState"}')).toBe(1);
    expect(sample(text, 'cam_messages_in_total{topic="AgentStateBatch"}')).toBe(1);
    expect(sample(text, 'cam_messages_in_total{topic="AgentAnnouncement"}')).toBe(1);
    expect(sample(text, 'cam_messages_out_total{topic="AgentState"}')).toBe(1);
    expect(sample(text, 'cam_rejected_messages_total{reason="not-owner"}')).toBe(1);
    expect(sample(text, 'cam_rejected_messages_total{reason="invalid"}')).toBe(0);
    expect(sample(text, 'cam_queue_drops_total{kind="overflow"}')).toBe(0);
    expect(sample(text, 'cam_queue_drops_total{kind="coalesced"}')).toBe(0);
    for (const reason of ['owner-left', 'worker-left', 'reclaimed', 'assigned']) {
      expect(sample(text, `cam_handovers_total{reason="${reason}"}`)).toBe(0);
    }
    expect(sample(text, 'cam_handover_held_agents')).toBe(0);
    expect(text).toContain('cam_hub_process_cpu_seconds_total');
    expect(text).toContain('cam_hub_process_resident_memory_bytes');

    await Promise.all([owner.close(), watcher.close(), worker.close()]);
    // The hub handles the closes on its own time: poll the exposition until the owner's agent is gone.
    let after = '';
    const deadline = Date.now() + 5_000;
    do {
      after = await (await fetch(`${hub.url}/metrics`)).text();
    } while (sample(after, 'cam_agents{owner_kind="tab"}') !== 0 && Date.now() < deadline);
    expect(sample(after, 'cam_agents{owner_kind="tab"}')).toBe(0);
    expect(sample(after, 'cam_connections{owner_kind="tab"}')).toBe(0);
  });
});

describe('bounded queues', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    // A small queue bound, so a receiver that stops reading overflows after the socket buffers fill.
    hub = await startCamHub({ signalr: { maxQueuedMessages: 16 } });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('closes a receiver whose queue of events overflows, counts it, and keeps serving the others', async () => {
    const { RawCamSocket } = await import('./helpers');
    const slow = await RawCamSocket.open(hub);
    expect((await slow.invoke('Hello', { protocolVersion: 1, ownerId: 'raw-stuck', ownerKind: 'external' })).error).toBeUndefined();
    expect((await slow.invoke('Subscribe', { topics: ['NoFlyZone'] })).error).toBeUndefined();
    slow.pause();
    const svc = await connect(hub, 'svc-flood', 'service');
    const watcher = await connect(hub, 'tab-flood-watch');
    await watcher.subscribe({ topics: ['NoFlyZone'] });
    let seen = 0;
    watcher.on('NoFlyZone', () => seen++);
    // Big polygons (about 10 KB each): a few MB fill the socket buffers, then the queue overflows.
    const points = Array.from({ length: 256 }, (_, i) => ({ lat: 37.7 + Math.sin(i / 40) / 100, lon: -122.4 + Math.cos(i / 40) / 100 }));
    let sent = 0;
    const overflowed = async () => {
      const text = await (await fetch(`${hub.url}/metrics`)).text();
      return sample(text, 'cam_queue_drops_total{kind="overflow"}') === 1;
    };
    while (!(await overflowed())) {
      if (sent >= 3_000) throw new Error('the paused receiver never overflowed');
      for (let round = 0; round < 10; round++) {
        // 8 at a time: the publisher's own invocations are bounded by the queue limit too.
        await Promise.all(
          Array.from({ length: 8 }, () => svc.publishNoFlyZone({ id: `flood-${sent++}`, area: { kind: 'polygon', points }, active: false })),
        );
      }
    }
    await until(() => seen === sent, 10_000, 'the reading watcher got every zone');
    // Counted once: the closed connection gets nothing more, however much is published after.
    await Promise.all(
      Array.from({ length: 8 }, () => svc.publishNoFlyZone({ id: `flood-${sent++}`, area: { kind: 'polygon', points }, active: false })),
    );
    await until(() => seen === sent, 10_000, 'the reading watcher got the zones after the overflow');
    expect(await metric(hub, 'cam_queue_drops_total{kind="overflow"}')).toBe(1);
    expect(await metric(hub, 'cam_queue_drops_total{kind="coalesced"}')).toBe(0);
    console.log(`bounded queues: the paused receiver overflowed after ${sent} zones of about 10 KB`);
    slow.close();
    await Promise.all([svc.close(), watcher.close()]);
  });
});

describe('coalesced states', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('counts every state a paused receiver loses to a newer one, while states keep flowing to the others', { timeout: 90_000 }, async () => {
    const agents = 200;
    const ids = Array.from({ length: agents }, (_, i) => `c-${i}`);
    const slow = await RawCamSocket.open(hub);
    expect((await slow.invoke('Hello', { protocolVersion: 1, ownerId: 'raw-slow', ownerKind: 'external' })).error).toBeUndefined();
    expect((await slow.invoke('Subscribe', { topics: ['AgentState'] })).error).toBeUndefined();
    slow.pause();
    const owner = await connect(hub, 'tab-coalesce');
    // The watcher follows one agent: a trickle it reads at once.
    const watcher = await connect(hub, 'tab-coalesce-watch');
    await watcher.subscribe({ topics: ['AgentState'], agentIds: ['c-0'] });
    let watcherGot = 0;
    let watcherSeq = -1;
    watcher.on('AgentState', (s) => {
      watcherGot++;
      watcherSeq = s.seq;
    });
    await Promise.all(ids.map((id) => owner.announce(announcement(id, 'tab-coalesce'))));

    // One batch of every agent's state per round (a simulation tick), until the paused socket's buffers
    // are full and its queue has replaced states; then some more rounds, which must count further.
    let seq = 0;
    const round = async () => {
      seq++;
      owner.publishStates(ids.map((id) => state(id, seq)));
      await new Promise((r) => setImmediate(r));
    };
    let coalesced = 0;
    while (coalesced < 1_000) {
      if (seq >= 3_000) throw new Error(`no coalescing after ${seq} rounds of ${agents} states`);
      for (let i = 0; i < 10; i++) await round();
      coalesced = (await metric(hub, 'cam_queue_drops_total{kind="coalesced"}')) ?? 0;
    }
    // States keep flowing to the receiver that reads.
    await until(() => watcherSeq === seq, 10_000, `the watcher got state ${seq}`);
    for (let i = 0; i < 20; i++) await round();
    await until(() => watcherSeq === seq, 10_000, `the watcher got state ${seq}`);
    const grown = (await metric(hub, 'cam_queue_drops_total{kind="coalesced"}')) ?? 0;
    expect(grown).toBeGreaterThan(coalesced);
    expect(await metric(hub, 'cam_queue_drops_total{kind="overflow"}')).toBe(0);

    // Read again: the paused receiver gets the newest state of every agent, and what it did not get
    // is exactly what was counted (each queued state was delivered or coalesced).
    slow.resume();
    const newest = new Map<string, number>();
    const lastSeq = seq;
    await until(
      () => {
        for (const m of slow.received) {
          const s = m.arguments?.[0] as { id: string; seq: number } | undefined;
          if (m.target === 'AgentState' && s) newest.set(s.id, Math.max(newest.get(s.id) ?? 0, s.seq));
        }
        return ids.every((id) => newest.get(id) === lastSeq);
      },
      20_000,
      'the paused receiver got the newest state of every agent',
    );
    const slowGot = slow.received.filter((m) => m.target === 'AgentState').length;
    const text = await scrape(hub);
    const out = sample(text, 'cam_messages_out_total{topic="AgentState"}')!;
    const drops = sample(text, 'cam_queue_drops_total{kind="coalesced"}')!;
    expect(slowGot).toBeLessThan(lastSeq * agents);
    expect(slowGot + watcherGot + drops).toBe(out);
    console.log(`coalesced states: ${lastSeq * agents} states published, the paused receiver got ${slowGot}, ${drops} coalesced`);
    slow.close();
    await Promise.all([owner.close(), watcher.close()]);
  });
});

describe('hand-overs', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startCamHub({ handover: { retryMs: 100 } });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('counts agents held for lack of a worker, and each hand-over by reason', { timeout: 30_000 }, async () => {
    const tab = await connect(hub, 'tab-h');
    await tab.announce(announcement('h-1', 'tab-h'));
    await tab.announce(announcement('h-2', 'tab-h'));
    await tab.close();
    // No worker yet: the hub holds both.
    await untilMetric(hub, 'cam_handover_held_agents', 2);
    expect(await metric(hub, 'cam_handovers_total{reason="owner-left"}')).toBe(0);

    const adoptedBy = (client: Awaited<ReturnType<typeof connect>>) =>
      within(new Promise<AdoptAgents>((resolve) => client.onAdopt(resolve)), 5_000, 'AdoptAgents');
    const first = await connect(hub, 'worker-h1', 'worker', { capacity: 10 });
    const firstAdoption = await adoptedBy(first);
    expect(firstAdoption.agents.map((a) => a.announcement.id).sort()).toEqual(['h-1', 'h-2']);
    await untilMetric(hub, 'cam_handovers_total{reason="owner-left"}', 2);
    expect(await metric(hub, 'cam_handover_held_agents')).toBe(0);

    const second = await connect(hub, 'worker-h2', 'worker', { capacity: 10 });
    const secondAdoption = adoptedBy(second);
    await first.close();
    expect((await secondAdoption).reason).toBe('worker-left');
    await untilMetric(hub, 'cam_handovers_total{reason="worker-left"}', 2);

    const back = await connect(hub, 'tab-h');
    await untilMetric(hub, 'cam_handovers_total{reason="reclaimed"}', 2);
    const snapshot = await back.getSnapshot();
    expect(snapshot.agents.filter((a) => a.announcement.ownerId === 'tab-h').length).toBe(2);

    await back.releaseAgents({ ids: ['h-1'] });
    await untilMetric(hub, 'cam_handovers_total{reason="assigned"}', 1);
    const text = await scrape(hub);
    expect(sample(text, 'cam_handovers_total{reason="owner-left"}')).toBe(2);
    expect(sample(text, 'cam_handovers_total{reason="worker-left"}')).toBe(2);
    expect(sample(text, 'cam_handovers_total{reason="reclaimed"}')).toBe(2);
    expect(sample(text, 'cam_handover_held_agents')).toBe(0);
    await Promise.all([back.close(), second.close()]);
  });
});
