// Every timeout of the SignalR layer on a ManualClock: nothing here waits for real time to pass.
// Most tests drive one hub endpoint directly through a fake transport (no sockets); the long-poll
// hold and the WebSocket close timeout need a real socket, on an ephemeral loopback port.
import { afterEach, describe, expect, it } from 'vitest';
import { ManualClock } from '../../src/signalr/clock';
import { ACK_INTERVAL_MS } from '../../src/signalr/connection';
import { TOMBSTONE_MS } from '../../src/signalr/endpoint';
import { MessageType } from '../../src/signalr/messages';
import { LongPollingTransport } from '../../src/signalr/transports/longpolling';
import { WebSocketTransport } from '../../src/signalr/transports/websocket';
import type { RunningHub } from '../../src/server';
import { RawClient, negotiateToken } from '../raw/raw-client';
import { FakeTransport, Harness } from './fake-transport';
import { diagEndpoint, startDiag, until, within } from './helpers';

let harness: Harness | undefined;
afterEach(() => {
  harness?.dispose();
  harness = undefined;
});

function make(...args: ConstructorParameters<typeof Harness>): Harness {
  harness = new Harness(...args);
  return harness;
}

describe('keep-alive', () => {
  it('pings every keepAliveIntervalMs while nothing else is sent, and a message in between moves the next ping', async () => {
    const h = make({ keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    expect(h.tickMs).toBe(500);
    const { t } = await h.connect();
    h.clock.advance(3000);
    expect(t.ofType(MessageType.Ping).map((w) => w.at)).toEqual([1000, 2000, 3000]);
    h.clock.advance(200);
    t.send({ type: MessageType.Invocation, invocationId: 'x', target: 'Echo', arguments: ['hi'] });
    const completion = await t.next((m) => m.invocationId === 'x', 'the Echo completion');
    expect(completion.at).toBe(3200);
    // Sent at 3200: the ticks at 3500 and 4000 see less than 1000 ms of silence, the one at 4500 pings.
    h.clock.advance(1800);
    expect(t.ofType(MessageType.Ping).map((w) => w.at)).toEqual([1000, 2000, 3000, 4500]);
  });

  it('sends no ping over long polling, which keeps itself alive', async () => {
    const h = make({ keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    const conn = h.endpoint.create({ user: undefined, negotiateVersion: 1, statefulRequested: false });
    const lp = new LongPollingTransport(conn, 90_000, h.clock);
    conn.attach(lp);
    conn.receive(Buffer.from('{"protocol":"json","version":1}\x1e'));
    h.clock.advance(5000);
    expect(conn.queued).toBe(0);
    expect(conn.state).toBe('connected');
  });
});

describe('client timeout', () => {
  it('closes a connection that sent nothing for clientTimeoutMs, with a Close naming the option', async () => {
    const h = make({ keepAliveIntervalMs: 1000, clientTimeoutMs: 4000 });
    const { conn, t } = await h.connect();
    h.clock.advance(3000);
    t.send({ type: MessageType.Ping }); // anything received restarts the count
    h.clock.advance(4000);
    expect(conn.state).toBe('connected'); // exactly 4000 ms of silence is not more than 4000
    h.clock.advance(500);
    expect(conn.state).toBe('closed');
    const message = 'Client timeout: nothing received for 4000 ms (clientTimeoutMs).';
    expect(t.ofType(MessageType.Close).map((w) => [w.at, w.message.error])).toEqual([[7500, message]]);
    expect(t.closed).toBe(true);
    const d = await h.disconnected(conn.connectionId);
    expect(d.reason).toEqual({ kind: 'clientTimeout', code: 4005, message });
    expect(d.error?.message).toBe(message);
  });

  it('closes a long-polling connection with no poll outstanding for clientTimeoutMs', async () => {
    const h = make({ clientTimeoutMs: 3000 });
    expect(h.tickMs).toBe(750);
    const conn = h.endpoint.create({ user: undefined, negotiateVersion: 1, statefulRequested: false });
    conn.attach(new LongPollingTransport(conn, 90_000, h.clock));
    conn.receive(Buffer.from('{"protocol":"json","version":1}\x1e'));
    h.clock.advance(3000);
    expect(conn.state).toBe('connected');
    h.clock.advance(750);
    expect(conn.state).toBe('closed');
    const d = await h.disconnected(conn.connectionId);
    expect(d.reason).toEqual({
      kind: 'clientTimeout',
      code: 4005,
      message: 'Long polling client stopped polling for 3000 ms (clientTimeoutMs).',
    });
  });
});

describe('handshake and connect timeouts', () => {
  it('answers a handshake error and closes when no handshake completes within handshakeTimeoutMs', () => {
    const h = make({ handshakeTimeoutMs: 2000 });
    expect(h.tickMs).toBe(1000);
    const { conn, t } = h.open();
    t.receive('{"protocol":"js'); // half a handshake does not stop the clock
    h.clock.advance(2000);
    expect(conn.state).toBe('handshake');
    h.clock.advance(1000);
    expect(conn.state).toBe('closed');
    const error = 'Handshake was not completed within 2000 ms (handshakeTimeoutMs).';
    expect(t.written).toEqual([{ at: 3000, message: { error } }]);
    expect(t.closed).toBe(true);
    expect(conn.closeReason).toEqual({ kind: 'handshakeTimeout', code: 4003, message: error });
    expect(h.endpoint.connections.size).toBe(0); // never connected: no onDisconnected either
  });

  it('a completed handshake is not subject to the handshake timeout', async () => {
    const h = make({ handshakeTimeoutMs: 2000, clientTimeoutMs: 60_000, keepAliveIntervalMs: 1000 });
    const { conn } = await h.connect();
    h.clock.advance(10_000);
    expect(conn.state).toBe('connected');
  });

  it('drops a negotiated connection that opens no transport within connectTimeoutMs, and forgets its id after the tombstone', () => {
    const h = make({ connectTimeoutMs: 1000 });
    expect(h.tickMs).toBe(1000);
    const conn = h.endpoint.create({ user: undefined, negotiateVersion: 1, statefulRequested: false });
    h.clock.advance(1000);
    expect(conn.state).toBe('negotiated');
    h.clock.advance(1000);
    expect(conn.state).toBe('closed');
    expect(conn.closeReason?.kind).toBe('connectTimeout');
    // Closed at 2000: its id still answers (a late poll gets 204, not 404) until more than TOMBSTONE_MS passed.
    expect(TOMBSTONE_MS).toBe(5000);
    h.clock.advance(TOMBSTONE_MS);
    expect(h.endpoint.byToken.get(conn.token)).toBe(conn);
    h.clock.advance(1000);
    expect(h.endpoint.byToken.has(conn.token)).toBe(false);
  });
});

describe('stateful reconnect window', () => {
  it('keeps a dropped stateful connection for disconnectGraceMs, then ends it as reconnectExpired', async () => {
    const h = make({ disconnectGraceMs: 3000, keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    const { conn, t } = await h.connect({ stateful: true });
    expect(conn.stateful).toBe(true);
    h.clock.advance(100);
    t.end(false);
    expect(conn.state).toBe('reconnecting');
    h.clock.advance(3000);
    expect(conn.state).toBe('reconnecting'); // lost at 100; at 3100 exactly 3000 ms have passed
    h.clock.advance(500);
    expect(conn.state).toBe('closed');
    const message = 'The client did not reconnect within 3000 ms (disconnectGraceMs).';
    const d = await h.disconnected(conn.connectionId);
    expect(d.reason).toEqual({ kind: 'reconnectExpired', code: 4006, message });
    expect(d.error?.message).toBe(message);
    expect(t.ofType(MessageType.Close)).toEqual([]); // there is no transport to send it on
  });

  it('a client back within the window keeps its connection and gets a Sequence, then the window no longer applies', async () => {
    const h = make({ disconnectGraceMs: 3000, keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    const { conn, t } = await h.connect({ stateful: true });
    t.end(false);
    h.clock.advance(2500);
    const t2 = new FakeTransport(h.clock).bind(conn);
    conn.reattach(t2);
    expect(conn.state).toBe('connected');
    expect(t2.written[0].message).toMatchObject({ type: MessageType.Sequence });
    h.clock.advance(10_000);
    expect(conn.state).toBe('connected');
    expect(t2.ofType(MessageType.Ping).length).toBeGreaterThan(0);
  });

  it('acknowledges received messages ACK_INTERVAL_MS after the first unacknowledged one', async () => {
    const h = make({ keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    const { t } = await h.connect({ stateful: true });
    // connect() sent one invocation at 0: the ack falls due at 1000 and goes out on the tick there.
    expect(ACK_INTERVAL_MS).toBe(1000);
    h.clock.advance(999);
    expect(t.ofType(MessageType.Ack)).toEqual([]);
    h.clock.advance(1);
    expect(t.ofType(MessageType.Ack)).toEqual([{ at: 1000, message: { type: MessageType.Ack, sequenceId: 1 } }]);
  });
});

describe('client results', () => {
  it('reject after their timeout on the hub clock, not before', async () => {
    const h = make({ keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    const { conn, t } = await h.connect();
    const answer = h.endpoint.clients.client(conn.connectionId).invoke('Ask', [7], { timeoutMs: 1500 });
    let settled = false;
    const outcome = answer.then(
      () => 'resolved',
      (e: Error) => e.message,
    );
    void outcome.then(() => (settled = true));
    await t.next((m) => m.type === MessageType.Invocation && m.target === 'Ask', 'the Ask invocation');
    h.clock.advance(1499);
    await Promise.resolve();
    expect(settled).toBe(false);
    h.clock.advance(1);
    expect(await within(outcome, 2000, 'the client result')).toBe("The client did not answer 'Ask' within 1500 ms.");
  });
});

describe('on sockets, time still from the ManualClock', () => {
  let hub: RunningHub | undefined;
  afterEach(async () => {
    await hub?.close();
    hub = undefined;
  });

  it('a held long poll returns 200 empty once longPollTimeoutMs passed on the clock', async () => {
    const clock = new ManualClock();
    hub = await startDiag({ clock, longPollTimeoutMs: 10_000, clientTimeoutMs: 60_000 });
    const { token } = await negotiateToken(hub.url);
    const url = `${hub.url}/diag?id=${encodeURIComponent(token)}`;
    const get = () => fetch(url, { signal: AbortSignal.timeout(5000) });
    expect((await get()).status).toBe(200); // the first poll opens the transport
    const post = await fetch(url, { method: 'POST', body: '{"protocol":"json","version":1}\x1e', signal: AbortSignal.timeout(5000) });
    expect(post.status).toBe(200);
    expect(await (await get()).text()).toBe('{}\x1e');
    const held = get();
    const conn = diagEndpoint(hub).byToken.get(token)!;
    const lp = conn.transport as LongPollingTransport;
    await until(() => lp.idleSince() === undefined, 5000, 'the server holds the poll');
    clock.advance(9_999);
    expect(lp.idleSince()).toBeUndefined();
    clock.advance(1);
    const res = await within(held, 5000, 'the held poll');
    expect(res.status).toBe(200);
    expect(await res.text()).toBe('');
    expect(conn.state).toBe('connected');
  });

  it('a closing WebSocket whose peer never answers the close frame is dropped after 2 s on the clock', async () => {
    const clock = new ManualClock();
    hub = await startDiag({ clock, clientTimeoutMs: 60_000 });
    const raw = await RawClient.connect(hub.url);
    try {
      const id = (await raw.invoke('ConnectionId', [])).result as string;
      const conn = diagEndpoint(hub).connections.get(id)!;
      const ws = (conn.transport as WebSocketTransport).socket;
      raw.socket.pause(); // the client reads nothing more: it never sees the close frame
      diagEndpoint(hub).abort(id, 'bye');
      expect(ws.readyState).toBe(ws.CLOSING);
      clock.advance(1999);
      expect(ws.readyState).toBe(ws.CLOSING);
      clock.advance(1);
      await until(() => ws.readyState === ws.CLOSED, 5000, 'the server drops the socket');
      expect(conn.closeReason).toEqual({ kind: 'aborted', code: 4001, message: 'bye' });
    } finally {
      raw.socket.destroy();
    }
  });
});
