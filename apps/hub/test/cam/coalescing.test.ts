import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, RawCamSocket, startCamHub, state, until } from './helpers';

// A receiver that stops reading gets the newest state of each agent once it reads again, never a
// backlog, and the other receivers are not delayed meanwhile.

const AGENTS = 50;
// Enough bytes that the socket and kernel buffers (a few MB on loopback) fill well before the end.
const ROUNDS = 2_000;

function percentile(values: number[], p: number): number {
  const sorted = [...values].sort((a, b) => a - b);
  return sorted[Math.min(sorted.length - 1, Math.floor((p / 100) * sorted.length))];
}

describe('state coalescing under a slow receiver', () => {
  let hub: RunningHub;
  let owner: CamClient;
  let fast: CamClient;
  let slow: RawCamSocket;

  beforeAll(async () => {
    hub = await startCamHub();
    owner = await connect(hub, 'tab-publisher');
    fast = await connect(hub, 'tab-fast');
    slow = await RawCamSocket.open(hub);
  });
  afterAll(async () => {
    slow.close();
    await Promise.all([owner.close(), fast.close()]);
    await hub.close();
  });

  it('the slow receiver ends with the newest state per agent from far fewer messages; the fast one keeps up', async () => {
    const ids = Array.from({ length: AGENTS }, (_, i) => `co-${i}`);
    for (const id of ids) await owner.announce(announcement(id, 'tab-publisher'));
    await fast.subscribe({ topics: ['AgentState'] });
    expect((await slow.invoke('Hello', { protocolVersion: 1, ownerId: 'raw-slow', ownerKind: 'external' })).error).toBeUndefined();
    expect((await slow.invoke('Subscribe', { topics: ['AgentState'] })).error).toBeUndefined();

    const latencies: number[] = [];
    const fastLast = new Map<string, number>();
    fast.on('AgentState', (s) => {
      latencies.push(Date.now() - s.t * 1000);
      fastLast.set(s.id, s.seq);
    });

    slow.pause();
    const started = Date.now();
    for (let round = 1; round <= ROUNDS; round++) {
      const t = Date.now() / 1000;
      owner.publishStates(ids.map((id) => ({ ...state(id, round), t })));
      await new Promise((resolve) => setImmediate(resolve));
    }
    await until(() => ids.every((id) => fastLast.get(id) === ROUNDS), 20_000, 'the fast receiver got every last state');
    const publishedMs = Date.now() - started;
    const p50 = percentile(latencies, 50);
    const p99 = percentile(latencies, 99);
    expect(latencies.length).toBe(AGENTS * ROUNDS);
    // Sanity bounds only: a stalled fan-out shows tens of seconds. The latency figure itself is
    // bench/hub-states (p50/p99 against its baseline); it is printed below for the record.
    expect(p50).toBeLessThan(5_000);
    expect(p99).toBeLessThan(10_000);

    slow.resume();
    const resumed = Date.now();
    const slowLast = new Map<string, number>();
    const order = new Map<string, number[]>();
    const read = () => {
      for (const m of slow.received.splice(0)) {
        if (m.target !== 'AgentState') continue;
        const s = m.arguments![0] as { id: string; seq: number };
        slowLast.set(s.id, s.seq);
        (order.get(s.id) ?? order.set(s.id, []).get(s.id)!).push(s.seq);
      }
      return ids.every((id) => slowLast.get(id) === ROUNDS);
    };
    await until(read, 20_000, 'the slow receiver got the newest state of every agent');
    const received = [...order.values()].reduce((n, seqs) => n + seqs.length, 0);
    expect(received).toBeLessThan((AGENTS * ROUNDS) / 2);
    for (const seqs of order.values()) {
      // Per agent, states arrive in publish order: a coalesced one is replaced, never overtaken.
      expect(seqs.every((seq, i) => i === 0 || seq > seqs[i - 1])).toBe(true);
    }
    console.log(
      `coalescing: slow receiver got ${received} of ${AGENTS * ROUNDS} states; fast p50 ${p50} ms, p99 ${p99} ms; ` +
        `publishing took ${publishedMs} ms, the slow catch-up ${Date.now() - resumed} ms`,
    );
  }, 90_000);
});
