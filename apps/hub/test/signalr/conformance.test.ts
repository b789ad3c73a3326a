// The diagnostics hub driven by the official Node client over every transport and hub protocol.
import * as signalR from '@microsoft/signalr';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import {
  MATRIX,
  closed,
  collect,
  connect,
  diagEndpoint,
  nextCall,
  startDiag,
  stopAll,
  until,
  within,
} from './helpers';

describe.each(MATRIX)('/diag over $transport with $protocol', (variant) => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startDiag();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('echoes nested values unchanged', async () => {
    const c = await connect(hub, { variant });
    try {
      const value = { a: [1, 2.5, -3, { b: 'x', c: [true, false, null] }], s: 'ünïcødé ✈', empty: {}, list: [] };
      expect(await c.invoke('Echo', value)).toEqual(value);
      expect(await c.invoke('Echo', 'a string')).toBe('a string');
      expect(await c.invoke('Echo', 42)).toBe(42);
      expect(await c.invoke('Echo', null)).toBeNull();
    } finally {
      await stopAll(c);
    }
  });

  it('delivers large server messages intact (multi-byte lengths in every framing)', async () => {
    const c = await connect(hub, { variant });
    try {
      for (const size of [125, 126, 65_535, 65_536, 300_000]) {
        const got = nextCall(c, 'Big');
        const text = 'ä'.repeat(size / 2) + 'z'.repeat(size % 2);
        diagEndpoint(hub).clients.client(c.connectionId!).send('Big', [text, size]);
        expect(await got).toEqual([text, size]);
      }
    } finally {
      await stopAll(c);
    }
  });

  it('reports the thrown message, unknown methods and wrong argument counts as errors', async () => {
    const c = await connect(hub, { variant });
    try {
      await expect(c.invoke('Throw', 'the reason')).rejects.toThrow('the reason');
      await expect(c.invoke('NoSuchMethod', 1)).rejects.toThrow("Unknown hub method 'NoSuchMethod'");
      await expect(c.invoke('Echo', 1, 2)).rejects.toThrow(
        "Failed to invoke 'Echo': invocation provides 2 argument(s) but target expects 1.",
      );
      // The connection survives all three.
      expect(await c.invoke('Echo', 'alive')).toBe('alive');
    } finally {
      await stopAll(c);
    }
  });

  it('sends a non-blocking invocation without a completion', async () => {
    const c = await connect(hub, { variant });
    try {
      const got = nextCall(c, 'Broadcast');
      await c.send('Broadcast', 'fire-and-forget');
      expect(await got).toEqual(['fire-and-forget']);
    } finally {
      await stopAll(c);
    }
  });

  it('streams from the server and completes', async () => {
    const c = await connect(hub, { variant });
    try {
      expect(await collect(c, 'Counter', 10, 1)).toEqual([0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
      expect(await collect(c, 'Counter', 0, 1)).toEqual([]);
      await expect(collect(c, 'Counter', 'x', 1)).rejects.toThrow('count must be a finite number');
    } finally {
      await stopAll(c);
    }
  });

  it('stops a server stream when the client cancels', async () => {
    const c = await connect(hub, { variant });
    try {
      const items: unknown[] = [];
      let sub: signalR.ISubscription<unknown> | undefined;
      await within(
        new Promise<void>((resolve, reject) => {
          sub = c.stream('Counter', 100_000, 10).subscribe({
            next: (x) => {
              items.push(x);
              if (items.length === 3) resolve();
            },
            complete: () => reject(new Error('completed instead of being cancelled')),
            error: reject,
          });
        }),
        5000,
        'three items',
      );
      sub!.dispose();
      const endpoint = diagEndpoint(hub);
      const conn = endpoint.connections.get(c.connectionId!)!;
      // The server observes the cancel and ends its generator.
      await until(() => endpoint.invocationsOf(conn)!.activeStreams === 0, 5000, 'the server stream stopped');
      expect(items).toEqual([0, 1, 2]);
      expect(await c.invoke('Echo', 'after cancel')).toBe('after cancel');
    } finally {
      await stopAll(c);
    }
  });

  it('sums a client-to-server stream', async () => {
    const c = await connect(hub, { variant });
    try {
      const subject = new signalR.Subject<number>();
      const result = c.invoke('Sum', subject);
      let expected = 0;
      for (let i = 1; i <= 100; i++) {
        subject.next(i);
        expected += i;
      }
      subject.complete();
      expect(await within(result, 5000, 'Sum')).toBe(expected);
      // An empty stream sums to zero; an error from the client fails the invocation.
      const empty = new signalR.Subject<number>();
      const zero = c.invoke('Sum', empty);
      empty.complete();
      expect(await zero).toBe(0);
      const failing = new signalR.Subject<number>();
      const failed = c.invoke('Sum', failing);
      failing.next(1);
      failing.error(new Error('client gave up'));
      await expect(failed).rejects.toThrow('client gave up');
    } finally {
      await stopAll(c);
    }
  });

  it('broadcasts to every connection', async () => {
    const cs = await Promise.all([connect(hub, { variant }), connect(hub, { variant }), connect(hub, { variant })]);
    try {
      const got = cs.map((c) => nextCall(c, 'Broadcast'));
      await cs[1].invoke('Broadcast', { n: 7 });
      expect(await Promise.all(got)).toEqual([[{ n: 7 }], [{ n: 7 }], [{ n: 7 }]]);
    } finally {
      await stopAll(...cs);
    }
  });

  it('delivers group messages to members only, and stops after LeaveGroup', async () => {
    const [a, b, outsider] = await Promise.all([
      connect(hub, { variant }),
      connect(hub, { variant }),
      connect(hub, { variant }),
    ]);
    const seen = new Map<string, unknown[][]>([['a', []], ['b', []], ['outsider', []]]);
    a.on('GroupMessage', (...args) => seen.get('a')!.push(args));
    b.on('GroupMessage', (...args) => seen.get('b')!.push(args));
    outsider.on('GroupMessage', (...args) => seen.get('outsider')!.push(args));
    try {
      await a.invoke('JoinGroup', 'g1');
      await b.invoke('JoinGroup', 'g1');
      await outsider.invoke('JoinGroup', 'other');
      await outsider.invoke('SendToGroup', 'g1', { v: 1 });
      // Per-connection order: a message enqueued before an Echo's completion arrives before it.
      await Promise.all([a.invoke('Echo', 0), b.invoke('Echo', 0), outsider.invoke('Echo', 0)]);
      expect(seen.get('a')).toEqual([['g1', { v: 1 }]]);
      expect(seen.get('b')).toEqual([['g1', { v: 1 }]]);
      expect(seen.get('outsider')).toEqual([]);

      await b.invoke('LeaveGroup', 'g1');
      await a.invoke('SendToGroup', 'g1', { v: 2 });
      await Promise.all([a.invoke('Echo', 0), b.invoke('Echo', 0)]);
      expect(seen.get('a')).toEqual([['g1', { v: 1 }], ['g1', { v: 2 }]]);
      expect(seen.get('b')).toEqual([['g1', { v: 1 }]]);
    } finally {
      await stopAll(a, b, outsider);
    }
  });

  it('returns client results, and client errors', async () => {
    const c = await connect(hub, { variant });
    try {
      c.on('Ask', (x: { q: number }) => ({ answer: x.q * 2 }));
      expect(await c.invoke('AskClient', { q: 21 })).toEqual({ answer: 42 });
      c.off('Ask');
      c.on('Ask', () => {
        throw new Error('no answer today');
      });
      await expect(c.invoke('AskClient', 1)).rejects.toThrow('no answer today');
    } finally {
      await stopAll(c);
    }
  });

  it('knows the caller connection id', async () => {
    const c = await connect(hub, { variant });
    try {
      const id = await c.invoke('ConnectionId');
      expect(typeof id).toBe('string');
      expect(id).toBe(c.connectionId);
      expect(diagEndpoint(hub).connectionIds()).toContain(id);
    } finally {
      await stopAll(c);
    }
    await until(() => !diagEndpoint(hub).connectionIds().includes(c.connectionId ?? ''), 5000, 'the connection left');
  });

  it('closes from the server with an error the client sees', async () => {
    const c = await connect(hub, { variant });
    const done = closed(c);
    const id = await c.invoke('ConnectionId');
    diagEndpoint(hub).abort(id as string, 'kicked by the test');
    const error = await done;
    expect(error?.message).toContain('kicked by the test');
    await until(() => !diagEndpoint(hub).connectionIds().includes(id as string), 5000, 'the connection left');
  });

  it('closes a connection that sends a message over the size limit, naming the limit', async () => {
    const small = await startDiag({ maximumReceiveMessageSize: 2048 });
    try {
      const c = await connect(small, { variant });
      const done = closed(c);
      expect(await c.invoke('Echo', 'x'.repeat(1000))).toHaveLength(1000);
      c.invoke('Echo', 'x'.repeat(5000)).catch(() => undefined);
      const error = await done;
      expect(error?.message).toContain('maximumReceiveMessageSize');
      expect(error?.message).toContain('2048');
    } finally {
      await small.close();
    }
  });
});
