// Stateful reconnect: the server cuts the WebSocket under a client mid-stream; the client comes
// back on the same connection and nothing is lost or duplicated in either direction.
import * as signalR from '@microsoft/signalr';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import { WebSocketTransport } from '../../src/signalr/transports/websocket';
import { closed, connect, diagEndpoint, startDiag, stopAll, until, within, type ProtocolName } from './helpers';

function cut(hub: RunningHub, connectionId: string): void {
  const conn = diagEndpoint(hub).connections.get(connectionId);
  const t = conn?.transport;
  if (!(t instanceof WebSocketTransport)) throw new Error('expected a WebSocket transport');
  // terminate(): no close frame, as when the network drops (the client sees 1006).
  t.socket.terminate();
}

describe.each<ProtocolName>(['json', 'messagepack'])('stateful reconnect with %s', (protocol) => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startDiag({ disconnectGraceMs: 5000 });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('negotiates stateful reconnect only when the client asks', async () => {
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1&useStatefulReconnect=true`, { method: 'POST' });
    expect((await res.json()).useStatefulReconnect).toBe(true);
    const plain = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { method: 'POST' });
    expect('useStatefulReconnect' in (await plain.json())).toBe(false);
  });

  it.each([
    { count: 300, delayMs: 2, cuts: [50, 150] },
    // No delay: many items are in flight when the socket drops, so replay must fill the gap.
    { count: 1000, delayMs: 0, cuts: [100, 600] },
  ])('keeps a server stream whole across two socket cuts ($count items, $delayMs ms apart)', async ({ count, delayMs, cuts }) => {
    const c = await connect(hub, { variant: { transport: 'WebSockets', protocol }, stateful: true });
    const id = c.connectionId!;
    expect(diagEndpoint(hub).connections.get(id)?.stateful).toBe(true);
    let reconnects = 0;
    let closes = 0;
    c.onreconnecting(() => reconnects++);
    c.onclose(() => closes++);
    try {
      const items: number[] = [];
      const done = within(
        new Promise<void>((resolve, reject) => {
          c.stream<number>('Counter', count, delayMs).subscribe({
            next: (x) => {
              items.push(x);
              if (cuts.includes(x)) cut(hub, id);
            },
            complete: resolve,
            error: reject,
          });
        }),
        20_000,
        'the stream to complete',
      );
      await done;
      expect(items).toEqual(Array.from({ length: count }, (_, i) => i));
      // Same connection throughout: no hub-level reconnect, no close, same id.
      expect(reconnects).toBe(0);
      expect(closes).toBe(0);
      expect(c.state).toBe(signalR.HubConnectionState.Connected);
      expect(await c.invoke('ConnectionId')).toBe(id);
      expect(diagEndpoint(hub).connectionIds()).toContain(id);
    } finally {
      await stopAll(c);
    }
  });

  it('delivers client messages sent around a cut exactly once', async () => {
    const c = await connect(hub, { variant: { transport: 'WebSockets', protocol }, stateful: true });
    const id = c.connectionId!;
    try {
      await c.invoke('JoinGroup', 'seq');
      const got: number[] = [];
      c.on('GroupMessage', (_g: string, x: number) => got.push(x));
      const sends: Promise<void>[] = [];
      for (let i = 0; i < 200; i++) {
        if (i === 70) cut(hub, id);
        sends.push(c.send('SendToGroup', 'seq', i));
      }
      await within(Promise.all(sends), 10_000, 'the sends');
      await until(() => got.length >= 200, 10_000, 'all 200 group messages arrived');
      expect(await c.invoke('Echo', 'end')).toBe('end');
      expect(got).toEqual(Array.from({ length: 200 }, (_, i) => i));
    } finally {
      await stopAll(c);
    }
  });

  it('fails a reconnect loudly when unacknowledged messages overflowed the replay buffer', async () => {
    const small = await startDiag({ statefulReconnectBufferSize: 600 });
    try {
      const c = await connect(small, { variant: { transport: 'WebSockets', protocol }, stateful: true });
      const id = c.connectionId!;
      const done = closed(c, 10_000);
      const endpoint = diagEndpoint(small);
      // Well over 600 bytes within the client's 1 s ack delay, then a cut.
      for (let i = 0; i < 40; i++) endpoint.clients.client(id).send('Load', [i, 'x'.repeat(40)]);
      await until(() => (endpoint.connections.get(id)?.queued ?? 1) === 0, 2000, 'the messages left');
      cut(small, id);
      const error = await done;
      expect(error?.message).toContain('statefulReconnectBufferSize');
      await until(() => !endpoint.connectionIds().includes(id), 5000, 'the connection ended');
    } finally {
      await small.close();
    }
  });

  it('ends the connection when the client does not come back within the grace period', async () => {
    const short = await startDiag({ disconnectGraceMs: 200 });
    try {
      const c = await connect(short, { variant: { transport: 'WebSockets', protocol }, stateful: true });
      const id = c.connectionId!;
      const endpoint = diagEndpoint(short);
      const conn = endpoint.connections.get(id)!;
      // A clean stop ends the connection at once: no grace period.
      await c.stop();
      await until(() => conn.state === 'closed', 2000, 'the clean stop ended the connection');
      expect(conn.lostAt).toBe(0);
      // Now a client that will not reconnect loses its socket.
      const c2 = await connect(short, { variant: { transport: 'WebSockets', protocol }, stateful: true });
      const conn2 = endpoint.connections.get(c2.connectionId!)!;
      (c2 as unknown as { connection: { features: { reconnect: boolean } } }).connection.features.reconnect = false;
      cut(short, c2.connectionId!);
      await until(() => conn2.state === 'reconnecting', 2000, 'the server noticed the cut');
      await until(() => conn2.state === 'closed', 3000, 'the grace period ended the connection');
      expect(endpoint.connectionIds()).not.toContain(c2.connectionId);
      await stopAll(c2);
    } finally {
      await short.close();
    }
  });
});
