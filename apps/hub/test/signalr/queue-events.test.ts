// HubOptions.onQueueEvent: a real hub and real sockets; a raw client that stops reading is the slow
// receiver. Every coalesced message is reported once (sent = delivered + coalesced), an overflow once
// per connection, and nothing for a receiver that keeps up.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { RunningHub } from '../../src/server';
import { resolveOptions } from '../../src/signalr/options';
import type { QueueEvent } from '../../src/signalr/types';
import { connect, diagEndpoint, startDiag, stopAll, until, within } from './helpers';

interface Stalled {
  ws: WebSocket;
  id: string;
  frames: string[];
}

/** A raw JSON client that completes the handshake and then stops reading its socket. */
async function stalled(hub: RunningHub): Promise<Stalled> {
  const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { method: 'POST' });
  const { connectionId, connectionToken } = (await res.json()) as { connectionId: string; connectionToken: string };
  const ws = new WebSocket(`${hub.url.replace('http', 'ws')}/diag?id=${connectionToken}`);
  const frames: string[] = [];
  ws.on('message', (d) => frames.push(d.toString()));
  await within(new Promise((r, j) => ws.once('open', r).once('error', j)), 5000, 'open');
  ws.send('{"protocol":"json","version":1}\x1e');
  await until(() => frames.length > 0, 5000, 'the handshake answer');
  await until(() => diagEndpoint(hub).connectionIds().includes(connectionId), 5000, 'the connection joined');
  ws.pause();
  return { ws, id: connectionId, frames };
}

/** Values of the client method `target` in the frames, in arrival order. */
function valuesOf(frames: string[], target: string): number[] {
  return frames
    .flatMap((f) => f.split('\x1e'))
    .filter((r) => r.includes(`"target":"${target}"`))
    .map((r) => (JSON.parse(r) as { arguments: number[] }).arguments[0]);
}

describe('onQueueEvent', () => {
  let hub: RunningHub;
  const events: QueueEvent[] = [];
  const count = (connectionId: string, kind: QueueEvent['kind']) =>
    events.filter((e) => e.connectionId === connectionId && e.kind === kind).length;

  beforeAll(async () => {
    hub = await startDiag({ maxQueuedMessages: 64, onQueueEvent: (e) => events.push(e) });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('reports every message a slow receiver loses to coalescing, and none for one that keeps up', { timeout: 60_000 }, async () => {
    const fast = await connect(hub);
    const slow = await stalled(hub);
    try {
      const endpoint = diagEndpoint(hub);
      const payload = 'p'.repeat(8 * 1024);
      let fastGot = -1;
      fast.on('State', (i: number) => (fastGot = i));
      // Keyed states to both, in bursts as a simulation tick would send, until the stalled socket's
      // buffers are full and its queue has replaced a few hundred states.
      let sent = 0;
      while (count(slow.id, 'coalesced') < 200) {
        if (sent >= 20_000) throw new Error(`no coalescing after ${sent} states of 8 KiB`);
        for (let i = 0; i < 20; i++) endpoint.clients.all.send('State', [sent++, payload], { coalesceKey: 'agent-1' });
        // The reading client keeps up (a burst is less than its socket takes), so it never queues.
        await until(() => fastGot === sent - 1, 10_000, `the fast client got state ${sent - 1}`);
      }
      // States keep flowing to the receiver that reads.
      await until(() => fastGot === sent - 1, 20_000, 'the fast client got the newest state');
      expect(endpoint.connectionIds()).toContain(slow.id);
      slow.ws.resume();
      await until(() => valuesOf(slow.frames, 'State').at(-1) === sent - 1, 20_000, 'the newest state reached the slow client');
      const delivered = valuesOf(slow.frames, 'State');
      // Nothing lost silently: each state was either delivered or reported as coalesced.
      expect(delivered.length + count(slow.id, 'coalesced')).toBe(sent);
      expect([...delivered].sort((a, b) => a - b)).toEqual(delivered);
      expect(count(fast.connectionId!, 'coalesced')).toBe(0);
      expect(count(slow.id, 'overflow')).toBe(0);
      // The event is one frozen object per connection and kind: reporting allocates nothing.
      const mine = events.filter((e) => e.connectionId === slow.id);
      expect(new Set(mine).size).toBe(1);
      expect(Object.isFrozen(mine[0])).toBe(true);
    } finally {
      slow.ws.terminate();
      await stopAll(fast);
    }
  });

  it('reports an overflow once, however many sends follow it', { timeout: 60_000 }, async () => {
    const slow = await stalled(hub);
    try {
      const endpoint = diagEndpoint(hub);
      const payload = 'p'.repeat(32 * 1024);
      let sent = 0;
      while (endpoint.connectionIds().includes(slow.id)) {
        if (sent >= 5_000) throw new Error(`the stalled connection never overflowed after ${sent} messages of 32 KiB`);
        for (let i = 0; i < 10; i++) endpoint.clients.all.send('Load', [sent++, payload]);
        await new Promise((r) => setImmediate(r));
      }
      expect(count(slow.id, 'overflow')).toBe(1);
      for (let i = 0; i < 100; i++) endpoint.clients.all.send('Load', [sent++, payload]);
      endpoint.clients.client(slow.id).send('Load', [sent++, payload]);
      expect(count(slow.id, 'overflow')).toBe(1);
      expect(count(slow.id, 'coalesced')).toBe(0);
    } finally {
      slow.ws.terminate();
    }
  });
});

describe('onQueueEvent that throws', () => {
  let hub: RunningHub;
  let calls = 0;
  beforeAll(async () => {
    hub = await startDiag({
      onQueueEvent: () => {
        calls++;
        throw new Error('hook broke');
      },
    });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('does not break the send: the error is logged and the newest value still arrives', { timeout: 60_000 }, async () => {
    const slow = await stalled(hub);
    try {
      const endpoint = diagEndpoint(hub);
      const payload = 'p'.repeat(8 * 1024);
      let sent = 0;
      while (calls === 0) {
        if (sent >= 20_000) throw new Error(`no coalescing after ${sent} states`);
        for (let i = 0; i < 20; i++) endpoint.clients.client(slow.id).send('State', [sent++, payload], { coalesceKey: 'k' });
        await new Promise((r) => setImmediate(r));
      }
      slow.ws.resume();
      await until(() => valuesOf(slow.frames, 'State').at(-1) === sent - 1, 20_000, 'the newest state');
      expect(endpoint.connectionIds()).toContain(slow.id);
    } finally {
      slow.ws.terminate();
    }
  });
});

describe('onQueueEvent option', () => {
  it('must be a function; the error names the option', () => {
    expect(() => resolveOptions({ onQueueEvent: 42 as unknown as () => void })).toThrow(
      "Hub option 'onQueueEvent' must be a function, got number.",
    );
    expect(resolveOptions({}).onQueueEvent).toBeUndefined();
  });
});
