// Seeded fuzz of stateful reconnect: a server stream and client sends run together while the
// server cuts the socket at moments drawn from a seeded generator (the interleaving with network
// timing still varies run to run). Every seed must end with both sequences whole.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import { WebSocketTransport } from '../../src/signalr/transports/websocket';
import { connect, diagEndpoint, startDiag, stopAll, until, within } from './helpers';

function rng(seed: number): () => number {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

describe('stateful reconnect under random cuts', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startDiag({ disconnectGraceMs: 10_000 });
  });
  afterAll(async () => {
    await hub.close();
  });

  it.each([1, 2, 3, 4, 5, 6])('seed %i: no gap and no duplicate in either direction', async (seed) => {
    const random = rng(seed);
    const protocol = random() < 0.5 ? 'json' : 'messagepack';
    const c = await connect(hub, { variant: { transport: 'WebSockets', protocol }, stateful: true });
    const id = c.connectionId!;
    const endpoint = diagEndpoint(hub);
    let cuts = 0;
    const cut = () => {
      const t = endpoint.connections.get(id)?.transport;
      if (t instanceof WebSocketTransport && t.socket.readyState === t.socket.OPEN) {
        t.socket.terminate();
        cuts++;
      }
    };
    try {
      await c.invoke('JoinGroup', 'fuzz');
      const echoed: number[] = [];
      c.on('GroupMessage', (_g: string, x: number) => echoed.push(x));
      const streamed: number[] = [];
      const count = 400;
      const stream = within(
        new Promise<void>((resolve, reject) => {
          c.stream<number>('Counter', count, 1).subscribe({
            next: (x) => {
              streamed.push(x);
              if (random() < 0.02) cut();
            },
            complete: resolve,
            error: reject,
          });
        }),
        30_000,
        'the stream',
      );
      const sends = 300;
      for (let i = 0; i < sends; i++) {
        await c.send('SendToGroup', 'fuzz', i);
        if (random() < 0.02) cut();
        if (random() < 0.1) await new Promise((r) => setTimeout(r, 1));
      }
      await stream;
      await until(() => echoed.length >= sends, 20_000, 'every group message');
      expect(await c.invoke('Echo', 'end')).toBe('end');
      expect(streamed).toEqual(Array.from({ length: count }, (_, i) => i));
      expect(echoed).toEqual(Array.from({ length: sends }, (_, i) => i));
      expect(cuts).toBeGreaterThan(0);
    } finally {
      await stopAll(c);
    }
  });
});
