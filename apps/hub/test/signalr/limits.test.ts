// Keep-alive and timeouts, the parallel invocation limit, and bounded per-connection queues with a
// stalled receiver, using the official client (and a raw ws client that stops reading).
import * as signalR from '@microsoft/signalr';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { RunningHub } from '../../src/server';
import { MATRIX, closed, connect, diagEndpoint, startDiag, stopAll, until, within } from './helpers';

describe.each(MATRIX)('timeouts over $transport/$protocol', (variant) => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startDiag({ keepAliveIntervalMs: 50, clientTimeoutMs: 1000 });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('keeps an idle connection alive with pings', async () => {
    // The client gives up after 800 ms of silence, so only the server's 50 ms pings keep it open.
    const c = await connect(hub, { variant, serverTimeoutMs: 800, keepAliveMs: 100 });
    let closedWith: Error | undefined | null = null;
    c.onclose((e) => (closedWith = e));
    try {
      await new Promise((r) => setTimeout(r, 2000));
      expect(closedWith).toBeNull();
      expect(c.state).toBe(signalR.HubConnectionState.Connected);
      expect(await c.invoke('Echo', 'still here')).toBe('still here');
    } finally {
      await stopAll(c);
    }
  });

  // A long-polling client is never silent (its polls count as traffic); its idle clean-up is tested below.
  if (variant.transport !== 'LongPolling') {
    it('closes a connection whose client went silent, naming clientTimeoutMs', async () => {
      // Client pings every 10 s, far past the server's 1 s client timeout.
      const c = await connect(hub, { variant, keepAliveMs: 10_000, serverTimeoutMs: 20_000 });
      const error = await closed(c, 5000);
      expect(error?.message).toContain('clientTimeoutMs');
    });
  }
});

describe('long polling idle clean-up', () => {
  it('drops a long-polling connection whose client stopped polling', async () => {
    // Generous idle bound so a busy machine's gaps between these requests do not trip it early.
    const hub = await startDiag({ clientTimeoutMs: 1000, longPollTimeoutMs: 100 });
    try {
      const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { method: 'POST' });
      const { connectionToken } = await res.json();
      const first = await fetch(`${hub.url}/diag?id=${connectionToken}`);
      expect(first.status).toBe(200);
      expect(await first.text()).toBe('');
      const endpoint = diagEndpoint(hub);
      const conn = endpoint.byToken.get(connectionToken)!;
      await fetch(`${hub.url}/diag?id=${connectionToken}`, { method: 'POST', body: '{"protocol":"json","version":1}\x1e' });
      // The handshake answer waits for the next poll; a held poll returns empty after longPollTimeoutMs.
      const poll = await fetch(`${hub.url}/diag?id=${connectionToken}`);
      expect(await poll.text()).toBe('{}\x1e');
      const empty = await fetch(`${hub.url}/diag?id=${connectionToken}`);
      expect(empty.status).toBe(200);
      expect(await empty.text()).toBe('');
      await until(() => conn.state === 'closed', 6000, 'the idle long-polling connection was dropped');
      const after = await fetch(`${hub.url}/diag?id=${connectionToken}`);
      expect(after.status).toBe(204);
    } finally {
      await hub.close();
    }
  });

  it('drops a negotiated connection that never opens a transport', async () => {
    const hub = await startDiag({ connectTimeoutMs: 100 });
    try {
      const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { method: 'POST' });
      const { connectionToken } = await res.json();
      const endpoint = diagEndpoint(hub);
      expect(endpoint.byToken.get(connectionToken)?.state).toBe('negotiated');
      await until(() => endpoint.byToken.get(connectionToken)?.state !== 'negotiated', 3000, 'the stale negotiation was dropped');
    } finally {
      await hub.close();
    }
  });
});

describe.each(MATRIX)('parallel invocations over $transport/$protocol', (variant) => {
  async function order(hub: RunningHub, parallel: boolean): Promise<string[]> {
    const c = await connect(hub, { variant });
    try {
      let answer!: (v: string) => void;
      const asked = new Promise<void>((resolve) => {
        c.on('Ask', () => {
          resolve();
          return new Promise<string>((r) => (answer = r));
        });
      });
      const done: string[] = [];
      const ask = c.invoke('AskClient', 'q').then(() => done.push('AskClient'));
      await within(asked, 5000, 'the Ask call');
      const echo = c.invoke('Echo', 'e').then(() => done.push('Echo'));
      if (parallel) {
        // With room for two, Echo completes while AskClient still waits for its answer.
        await within(echo, 5000, 'Echo beside AskClient');
      } else {
        // Give a queued Echo every chance to overtake if the limit were not enforced.
        await new Promise((r) => setTimeout(r, 200));
      }
      answer('a');
      await within(Promise.all([ask, echo]), 5000, 'both invocations');
      return done;
    } finally {
      await stopAll(c);
    }
  }

  it('runs one invocation at a time by default; later ones queue, they do not fail', async () => {
    const hub = await startDiag();
    try {
      expect(await order(hub, false)).toEqual(['AskClient', 'Echo']);
    } finally {
      await hub.close();
    }
  });

  it('runs invocations side by side when maximumParallelInvocationsPerClient allows', async () => {
    const hub = await startDiag({ maximumParallelInvocationsPerClient: 2 });
    try {
      expect(await order(hub, true)).toEqual(['Echo', 'AskClient']);
    } finally {
      await hub.close();
    }
  });
});

describe('client results', () => {
  it('fail with a timeout when the client does not answer', async () => {
    const hub = await startDiag({ clientResultTimeoutMs: 200 });
    try {
      const c = await connect(hub);
      c.on('Ask', () => new Promise(() => undefined));
      await expect(c.invoke('AskClient', 1)).rejects.toThrow('did not answer');
      await stopAll(c);
    } finally {
      await hub.close();
    }
  });

  it('fail when the client disconnects before answering', async () => {
    const hub = await startDiag();
    try {
      const c = await connect(hub);
      const id = c.connectionId!;
      const asked = new Promise<void>((resolve) =>
        c.on('Ask', () => {
          resolve();
          return new Promise(() => undefined);
        }),
      );
      const endpoint = diagEndpoint(hub);
      const result = endpoint.clients.client(id).invoke('Ask', [1]);
      result.catch(() => undefined);
      await within(asked, 5000, 'the Ask invocation');
      await c.stop();
      await expect(within(result, 5000, 'client result')).rejects.toThrow('connection closed');
      await expect(endpoint.clients.client('nobody').invoke('Ask', [1])).rejects.toThrow(
        "Connection 'nobody' is not connected.",
      );
    } finally {
      await hub.close();
    }
  });
});

describe('a stalled receiver', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startDiag({ maxQueuedMessages: 64 });
  });
  afterAll(async () => {
    await hub.close();
  });

  /** A raw client that completes the handshake and then stops reading its socket. */
  async function stalled(): Promise<{ ws: WebSocket; id: string; frames: string[] }> {
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { method: 'POST' });
    const { connectionId, connectionToken } = await res.json();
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

  it('never delays others and is closed when its queue overflows, with an error naming the limit', { timeout: 150_000 }, async () => {
    const fast = await connect(hub);
    const slow = await stalled();
    try {
      const endpoint = diagEndpoint(hub);
      const payload = 'p'.repeat(32 * 1024);
      let received = 0;
      fast.on('Load', () => received++);
      // 22 MB: more than loopback socket buffers hold for the stalled client.
      const total = 700;
      // In bursts, as a simulation tick would send; the fast client reads between bursts. A burst waits
      // until it is within 30 messages (under the limit of 64), so that a busy machine cannot turn the
      // fast client into a slow one: the stalled client overflows either way.
      for (let i = 0; i < total; i++) {
        endpoint.clients.all.send('Load', [i, payload]);
        if (i % 10 === 9) await until(() => received >= i - 30, 60_000, 'the fast client kept up with the bursts', { everyMs: 1 });
      }
      // The fast client gets everything while the stalled one cannot read.
      // Loose bound: on a busy 2-core machine other test files' hub processes compete for the CPU.
      await until(() => received === total, 100_000, 'the fast client received every message');
      await until(() => !endpoint.connectionIds().includes(slow.id), 5000, 'the stalled connection was closed');
      expect(endpoint.connectionIds()).toContain(fast.connectionId);
      // Once it reads again, the stalled client finds the reason in the Close message.
      slow.ws.resume();
      await until(() => slow.frames.some((f) => f.includes('"type":7')), 30_000, 'the Close message');
      const close = JSON.parse(slow.frames.find((f) => f.includes('"type":7'))!.split('\x1e')[0]);
      expect(close.error).toContain('maxQueuedMessages');
      expect(close.error).toContain('64');
    } finally {
      slow.ws.terminate();
      await stopAll(fast);
    }
  });

  it('replaces queued coalescible messages with the newest value instead of overflowing', async () => {
    const slow = await stalled();
    try {
      const endpoint = diagEndpoint(hub);
      const payload = 'p'.repeat(8 * 1024);
      const total = 2000;
      for (let i = 0; i < total; i++) {
        endpoint.clients.client(slow.id).send('State', [i, payload], { coalesceKey: 'agent-1' });
      }
      // Far more than 64 messages were sent, yet the connection stays: one queued slot per key.
      expect(endpoint.connectionIds()).toContain(slow.id);
      expect(endpoint.connections.get(slow.id)!.queued).toBeLessThanOrEqual(1);
      slow.ws.resume();
      const last = () => slow.frames.at(-1) ?? '';
      await until(() => last().includes(`"arguments":[${total - 1},`), 15_000, 'the newest value arrived');
      const values = slow.frames
        .flatMap((f) => f.split('\x1e'))
        .filter((r) => r.includes('"target":"State"'))
        .map((r) => JSON.parse(r).arguments[0] as number);
      // In order, newest last, and fewer than sent: stale values were replaced.
      expect(values.at(-1)).toBe(total - 1);
      expect(values.length).toBeLessThan(total);
      expect([...values].sort((a, b) => a - b)).toEqual(values);
    } finally {
      slow.ws.terminate();
    }
  });
});
