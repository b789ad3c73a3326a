import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import { announcement, connect, startCamHub, state, until } from './helpers';


// GET /metrics: Prometheus text with the named CAM series.

function sample(text: string, series: string): number | undefined {
  const line = text.split('\n').find((l) => l.startsWith(`${series} `));
  return line === undefined ? undefined : Number(line.slice(series.length + 1));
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
    console.log(`bounded queues: the paused receiver overflowed after ${sent} zones of about 10 KB`);
    slow.close();
    await Promise.all([svc.close(), watcher.close()]);
  });
});
