// Every way a connection ends reaches the hub's onDisconnected (and ServerConnection.closeReason) as
// a typed CloseReason, with the human text next to it. One hub endpoint, a fake transport, no sockets.
import { afterEach, describe, expect, it } from 'vitest';
import { CloseEvents, closeEventOf, type CloseKind } from '../../src/signalr/index';
import { MessageType } from '../../src/signalr/messages';
import type { HubInvocationContext } from '../../src/signalr/types';
import { FakeTransport, Harness } from './fake-transport';

let harness: Harness | undefined;
afterEach(() => {
  harness?.dispose();
  harness = undefined;
});

function make(...args: ConstructorParameters<typeof Harness>): Harness {
  harness = new Harness(...args);
  return harness;
}

const never = () => new Promise<never>(() => undefined);

describe('CloseEvents', () => {
  it('gives every kind one distinct code, and finds the event of a kind', () => {
    const events = Object.values(CloseEvents);
    expect(new Set(events.map((e) => e.kind)).size).toBe(events.length);
    expect(new Set(events.map((e) => e.code)).size).toBe(events.length);
    for (const e of events) expect(closeEventOf(e.kind)).toBe(e);
    expect(CloseEvents.ReconnectExpired).toEqual({ kind: 'reconnectExpired', code: 4006 });
  });
});

describe('close reasons reach onDisconnected', () => {
  it('clientClosed: a Close message, with or without an error', async () => {
    const h = make();
    const a = await h.connect();
    a.t.send({ type: MessageType.Close });
    expect(await h.disconnected(a.conn.connectionId)).toMatchObject({ error: undefined, reason: { kind: 'clientClosed', code: 1000, message: undefined } });
    const b = await h.connect();
    b.t.send({ type: MessageType.Close, error: 'client gave up' });
    const d = await h.disconnected(b.conn.connectionId);
    expect(d.reason).toEqual({ kind: 'clientClosed', code: 1000, message: 'client gave up' });
    expect(d.error?.message).toBe('client gave up');
    expect(b.t.ofType(MessageType.Close)).toEqual([]); // the client closed: no Close back
  });

  it('transportClosed and transportLost: the socket ends cleanly, or drops without stateful reconnect', async () => {
    const h = make();
    const a = await h.connect();
    a.t.end(true);
    expect((await h.disconnected(a.conn.connectionId)).reason).toEqual({ kind: 'transportClosed', code: 4000, message: undefined });
    const b = await h.connect();
    b.t.end(false);
    const d = await h.disconnected(b.conn.connectionId);
    expect(d.reason).toEqual({ kind: 'transportLost', code: 1006, message: 'The transport closed unexpectedly.' });
    expect(d.error?.message).toBe('The transport closed unexpectedly.');
  });

  it('aborted: the app closes a connection from inside a call or from the hub context', async () => {
    const h = make({}, {
      Kick(this: HubInvocationContext) {
        this.context.abort('kicked');
      },
    });
    const a = await h.connect();
    a.t.send({ type: MessageType.Invocation, target: 'Kick', arguments: [] });
    expect((await h.disconnected(a.conn.connectionId)).reason).toEqual({ kind: 'aborted', code: 4001, message: 'kicked' });
    expect(a.t.ofType(MessageType.Close).map((w) => w.message.error)).toEqual(['kicked']);
    const b = await h.connect();
    h.endpoint.abort(b.conn.connectionId);
    expect((await h.disconnected(b.conn.connectionId)).reason).toEqual({ kind: 'aborted', code: 4001, message: undefined });
  });

  it('serverShutdown: every connection gets a Close that allows reconnecting', async () => {
    const h = make();
    const a = await h.connect();
    h.endpoint.shutdown();
    expect((await h.disconnected(a.conn.connectionId)).reason).toEqual({ kind: 'serverShutdown', code: 1001, message: 'Server is shutting down.' });
    expect(a.t.ofType(MessageType.Close).map((w) => w.message)).toEqual([
      { type: MessageType.Close, error: 'Server is shutting down.', allowReconnect: true },
    ]);
  });

  it('protocolError and messageTooLarge: what the client sent cannot be read', async () => {
    const h = make({ maximumReceiveMessageSize: 100 });
    const a = await h.connect();
    a.t.receive('{"type":"one"}\x1e');
    expect((await h.disconnected(a.conn.connectionId)).reason).toEqual({
      kind: 'protocolError',
      code: 1002,
      message: "Invalid message: 'type' must be a number, got string.",
    });
    const b = await h.connect();
    b.t.send({ type: MessageType.Invocation, target: 'Echo', arguments: ['x'.repeat(200)] });
    const d = await h.disconnected(b.conn.connectionId);
    expect(d.reason.kind).toBe('messageTooLarge');
    expect(d.reason.code).toBe(1009);
    expect(d.reason.message).toMatch(/exceeds the maximum message size of 100 bytes \(maximumReceiveMessageSize\)/);
  });

  it('queueOverflow: a receiver too slow for maxQueuedMessages', async () => {
    const h = make({ maxQueuedMessages: 2 });
    const a = await h.connect();
    a.t.blocked = true;
    for (let i = 0; i < 3; i++) h.endpoint.clients.client(a.conn.connectionId).send('Tick', [i]);
    const d = await h.disconnected(a.conn.connectionId);
    expect(d.reason).toEqual({
      kind: 'queueOverflow',
      code: 4008,
      message: 'Outbound queue limit exceeded: more than 2 messages waiting for a slow connection (maxQueuedMessages).',
    });
  });

  it('inboundOverflow: more invocations waiting, or more unread stream items, than maxQueuedMessages', async () => {
    const h = make({ maxQueuedMessages: 2 }, {
      Hang: never,
      Ignore: (_items: AsyncIterable<unknown>) => never(),
    });
    const a = await h.connect();
    for (let i = 0; i < 4; i++) a.t.send({ type: MessageType.Invocation, invocationId: `h${i}`, target: 'Hang', arguments: [] });
    const d = await h.disconnected(a.conn.connectionId);
    expect(d.reason.kind).toBe('inboundOverflow');
    expect(d.reason.message).toMatch(/^Too many invocations waiting: more than 2 queued/);
    const b = await h.connect();
    b.t.send({ type: MessageType.Invocation, invocationId: 's', target: 'Ignore', arguments: [], streamIds: ['up'] });
    for (let i = 0; i < 3; i++) b.t.send({ type: MessageType.StreamItem, invocationId: 'up', item: i });
    expect((await h.disconnected(b.conn.connectionId)).reason).toEqual({
      kind: 'inboundOverflow',
      code: 4009,
      message: "Client stream 'up' has more than 2 unread items (maxQueuedMessages).",
    });
  });

  it('serverError: onConnected fails', async () => {
    const h = make({}, {}, () => {
      throw new Error('no room');
    });
    const { conn, t } = h.open();
    t.receive('{"protocol":"json","version":1}\x1e');
    expect((await h.disconnected(conn.connectionId)).reason).toEqual({ kind: 'serverError', code: 1011, message: 'onConnected failed: no room' });
  });

  it('handshakeFailed: the connection ends before it was connected (closeReason only)', () => {
    const h = make();
    const { conn, t } = h.open();
    t.receive('{"protocol":"xml","version":1}\x1e');
    expect(conn.closeReason).toEqual({ kind: 'handshakeFailed', code: 4002, message: "The protocol 'xml' is not supported." });
    expect(t.written.map((w) => w.message)).toEqual([{ error: "The protocol 'xml' is not supported." }]);
  });

  it('reconnectBufferExceeded: the replay would need messages the full buffer dropped', async () => {
    const h = make({ statefulReconnectBufferSize: 200, keepAliveIntervalMs: 1000, clientTimeoutMs: 60_000 });
    const { conn, t } = await h.connect({ stateful: true });
    for (let i = 0; i < 10; i++) h.endpoint.clients.client(conn.connectionId).send('Tick', [i, 'x'.repeat(40)]);
    t.end(false);
    const t2 = new FakeTransport(h.clock).bind(conn);
    conn.reattach(t2);
    const d = await h.disconnected(conn.connectionId);
    expect(d.reason.kind).toBe('reconnectBufferExceeded');
    expect(d.reason.message).toMatch(/exceeded the replay buffer of 200 bytes \(statefulReconnectBufferSize\)/);
    expect(t2.written.map((w) => w.message.type)).toEqual([MessageType.Sequence, MessageType.Close]);
  });

  it('covers every kind the library defines', () => {
    // The tests above and timeouts.test.ts (clientTimeout, handshakeTimeout, connectTimeout,
    // reconnectExpired) name each kind; a new kind must get a test too.
    const tested: CloseKind[] = [
      'clientClosed', 'transportClosed', 'transportLost', 'aborted', 'serverShutdown', 'protocolError', 'messageTooLarge',
      'queueOverflow', 'inboundOverflow', 'serverError', 'handshakeFailed', 'reconnectBufferExceeded',
      'clientTimeout', 'handshakeTimeout', 'connectTimeout', 'reconnectExpired',
    ];
    expect(new Set(tested)).toEqual(new Set(Object.values(CloseEvents).map((e) => e.kind)));
  });
});
