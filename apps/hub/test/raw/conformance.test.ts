// Conformance of the SignalR layer over raw sockets, in the manner of socket.io's language-neutral
// suite: each /diag method's exact wire behaviour in both hub protocols, keep-alive pings, Close.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { RawClient } from './raw-client';
import { jsonRecord, msgpackMessage, write, type WireMessage } from './wire';
import { startDiagHub, type TestHub } from './hub';

const KEEP_ALIVE_MS = 200;

let hub: TestHub;

beforeAll(async () => {
  hub = await startDiagHub({ keepAliveIntervalMs: KEEP_ALIVE_MS });
});

afterAll(async () => {
  await hub?.close();
});

function streamInvocation(c: RawClient, id: string, target: string, args: unknown[]): void {
  c.send(c.protocol === 'json' ? write.json.streamInvocation(id, target, args) : write.msgpack.streamInvocation(id, target, args));
}

describe('JSON invocation and completion', () => {
  it('Echo round trip: the Completion carries the invocationId and the result, and no headers field', async () => {
    const c = await RawClient.connect(hub.url);
    const value = { n: 1.5, s: 'é ✓', list: [true, null, { deep: [1] }] };
    c.send(jsonRecord({ type: 1, invocationId: 'abc', target: 'Echo', arguments: [value] }));
    const done = await c.next((m) => m.type === 3);
    expect(done.raw).toEqual({ type: 3, invocationId: 'abc', result: value });
    expect(c.frameKinds.every((binary) => !binary)).toBe(true); // JSON goes out in text frames
    await c.close();
  });

  it('Echo of null and of a string returns exactly that', async () => {
    const c = await RawClient.connect(hub.url);
    const nul = await c.invoke('Echo', [null]);
    expect(nul.raw).toHaveProperty('result', null);
    expect((await c.invoke('Echo', ['plain'])).result).toBe('plain');
    await c.close();
  });

  it('JoinGroup completes without a result (a void completion)', async () => {
    const c = await RawClient.connect(hub.url);
    const done = await c.invoke('JoinGroup', ['void-check']);
    expect(done.error).toBeUndefined();
    expect(done.raw).not.toHaveProperty('headers');
    await c.close();
  });

  it('invocations without an invocationId are run and not answered', async () => {
    const a = await RawClient.connect(hub.url);
    const b = await RawClient.connect(hub.url);
    a.send(write.json.invocation(undefined, 'Broadcast', ['fire and forget']));
    const got = await b.next((m) => m.type === 1 && m.target === 'Broadcast');
    expect(got.arguments).toEqual(['fire and forget']);
    await a.next((m) => m.type === 1 && m.target === 'Broadcast');
    expect((await a.invoke('Echo', [1])).result).toBe(1);
    expect(a.received.filter((m) => m.type === 3)).toEqual([]);
    await a.close();
    await b.close();
  });

  it('invocations sent back to back complete in the order sent (one at a time per client)', async () => {
    const c = await RawClient.connect(hub.url);
    const ids = Array.from({ length: 50 }, (_, i) => `o${i}`);
    c.send(ids.map((id, i) => write.json.invocation(id, 'Echo', [i])).join(''));
    await c.next((m) => m.type === 3 && m.invocationId === 'o49');
    const order = [...c.received.filter((m) => m.type === 3).map((m) => m.invocationId), 'o49'];
    expect(order).toEqual(ids);
    await c.close();
  });

  it('the server answers client pings with nothing and keeps the connection', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.ping());
    expect((await c.invoke('Echo', ['after ping'])).result).toBe('after ping');
    await c.close();
  });
});

describe('MessagePack invocation and completion', () => {
  it('Echo round trip: [3, headers, invocationId, 3, result], in binary frames', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(msgpackMessage([1, {}, 'm1', 'Echo', [{ x: 1, y: [2, 3] }], []]));
    const done = await c.next((m) => m.type === 3);
    expect(done.raw).toEqual([3, {}, 'm1', 3, { x: 1, y: [2, 3] }]);
    expect(c.frameKinds.slice(1).every((binary) => binary)).toBe(true);
    await c.close();
  });

  it('server-to-client Invocation is [1, headers, invocationId|nil, target, args, streamIds]: six elements, as ASP.NET Core writes (signalrcore reads index 5)', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(msgpackMessage([1, {}, 'b1', 'Broadcast', ['six'], []]));
    const b = await c.next((m) => m.type === 1 && m.target === 'Broadcast');
    expect(b.raw).toEqual([1, {}, null, 'Broadcast', ['six'], []]);
    c.send(msgpackMessage([1, {}, 'a1', 'AskClient', ['q'], []]));
    const ask = await c.next((m) => m.type === 1 && m.target === 'Ask');
    const raw = ask.raw as unknown[];
    expect(raw.length).toBe(6);
    expect(raw[5]).toEqual([]);
    c.send(msgpackMessage([3, {}, ask.invocationId, 3, 'answer']));
    expect((await c.next((m) => m.type === 3 && m.invocationId === 'a1')).result).toBe('answer');
    await c.close();
  });

  it('Throw: [3, headers, invocationId, 1, error]', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(msgpackMessage([1, {}, 'm2', 'Throw', ['bad thing'], []]));
    const done = await c.next((m) => m.type === 3);
    const raw = done.raw as unknown[];
    expect(raw.slice(0, 4)).toEqual([3, {}, 'm2', 1]);
    expect(String(raw[4])).toMatch(/bad thing/);
    await c.close();
  });
});

describe('streams', () => {
  for (const protocol of ['json', 'messagepack'] as const) {
    it(`${protocol}: Counter(5, 10) streams 0..4 in order, then a Completion without error`, async () => {
      const c = await RawClient.connect(hub.url, protocol);
      streamInvocation(c, 's1', 'Counter', [5, 10]);
      const done = await c.next((m) => m.type === 3 && m.invocationId === 's1');
      expect(done.error).toBeUndefined();
      const items = c.received.filter((m) => m.type === 2 && m.invocationId === 's1').map((m) => m.item);
      expect(items).toEqual([0, 1, 2, 3, 4]);
      await c.close();
    });
  }

  it('CancelInvocation stops the stream early', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.streamInvocation('long', 'Counter', [1000, 10]));
    await c.next((m) => m.type === 2 && m.invocationId === 'long' && m.item === 2);
    c.send(write.json.cancel('long'));
    // a bounded look for items still flowing after the cancel
    await new Promise<void>((resolve) => setTimeout(resolve, 500));
    const before = c.received.filter((m) => m.type === 2).length;
    await new Promise<void>((resolve) => setTimeout(resolve, 300));
    const after = c.received.filter((m) => m.type === 2).length;
    expect(after).toBe(before);
    expect(before).toBeLessThan(10);
    expect((await c.invoke('Echo', ['still open'])).result).toBe('still open');
    await c.close();
  });

  it('Sum adds a client-to-server stream', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.invocation('sum', 'Sum', [], ['up']));
    for (const n of [1, 2, 3.5, 10]) c.send(write.json.streamItem('up', n));
    c.send(write.json.completion('up'));
    const done = await c.next((m) => m.type === 3 && m.invocationId === 'sum');
    expect(done.error).toBeUndefined();
    expect(done.result).toBe(16.5);
    await c.close();
  });

  it('Sum of an empty stream is 0', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.invocation('sum0', 'Sum', [], ['up0']));
    c.send(write.json.completion('up0'));
    const done = await c.next((m) => m.type === 3 && m.invocationId === 'sum0');
    expect(done.result).toBe(0);
    await c.close();
  });
});

describe('server-to-client invocations', () => {
  it('Broadcast reaches every /diag connection, JSON and MessagePack alike, with no invocationId', async () => {
    const a = await RawClient.connect(hub.url);
    const b = await RawClient.connect(hub.url);
    const m = await RawClient.connect(hub.url, 'messagepack');
    const done = await a.invoke('Broadcast', [{ hello: 'all' }]);
    expect(done.error).toBeUndefined();
    for (const c of [a, b, m]) {
      const got = await c.next((x) => x.type === 1 && x.target === 'Broadcast');
      expect(got.arguments).toEqual([{ hello: 'all' }]);
      expect(got.invocationId).toBeUndefined();
    }
    const jsonB = (await sendAndReceive(a, b)).raw as Record<string, unknown>;
    expect(Object.keys(jsonB).sort()).toEqual(['arguments', 'target', 'type']);
    for (const c of [a, b, m]) await c.close();
  });

  async function sendAndReceive(from: RawClient, to: RawClient): Promise<WireMessage> {
    await from.invoke('Broadcast', ['shape']);
    return to.next((x) => x.type === 1 && x.target === 'Broadcast');
  }

  it('groups: only members get GroupMessage(g, x); after LeaveGroup, no more', async () => {
    const member = await RawClient.connect(hub.url);
    const other = await RawClient.connect(hub.url);
    expect((await member.invoke('JoinGroup', ['pilots'])).error).toBeUndefined();
    await other.invoke('SendToGroup', ['pilots', { n: 1 }]);
    const got = await member.next((m) => m.type === 1 && m.target === 'GroupMessage');
    expect(got.arguments).toEqual(['pilots', { n: 1 }]);
    // other is not a member: a Broadcast afterwards arrives, a GroupMessage never did
    await other.invoke('Broadcast', ['marker']);
    await other.next((m) => m.type === 1 && m.target === 'Broadcast');
    expect(other.received.filter((m) => m.target === 'GroupMessage')).toEqual([]);

    await member.invoke('LeaveGroup', ['pilots']);
    await other.invoke('SendToGroup', ['pilots', { n: 2 }]);
    await other.invoke('Broadcast', ['marker 2']);
    await member.next((m) => m.type === 1 && m.target === 'Broadcast' && m.arguments?.[0] === 'marker 2');
    expect(member.received.filter((m) => m.target === 'GroupMessage')).toEqual([]);
    await member.close();
    await other.close();
  });

  it('AskClient: the server invokes Ask(x) with an invocationId and returns the client answer', async () => {
    const c = await RawClient.connect(hub.url);
    const id = c.newId();
    c.send(write.json.invocation(id, 'AskClient', ['question']));
    const ask = await c.next((m) => m.type === 1 && m.target === 'Ask');
    expect(ask.arguments).toEqual(['question']);
    expect(typeof ask.invocationId).toBe('string');
    c.send(write.json.completion(ask.invocationId!, 'the answer'));
    const done = await c.next((m) => m.type === 3 && m.invocationId === id);
    expect(done.result).toBe('the answer');
    await c.close();
  });

  it('AskClient: a client error becomes the error of the caller', async () => {
    const c = await RawClient.connect(hub.url);
    const id = c.newId();
    c.send(write.json.invocation(id, 'AskClient', ['question']));
    const ask = await c.next((m) => m.type === 1 && m.target === 'Ask');
    c.send(jsonRecord({ type: 3, invocationId: ask.invocationId, error: 'client says no' }));
    const done = await c.next((m) => m.type === 3 && m.invocationId === id);
    expect(done.error).toMatch(/client says no/);
    await c.close();
  });
});

describe('keep-alive and close', () => {
  // Bounds are loose (timers run late on a busy machine) but far below the 15 s default interval.
  const PING_BOUND_MS = KEEP_ALIVE_MS * 10;

  it(`a Ping arrives within the keep-alive interval (${KEEP_ALIVE_MS} ms) of an idle connection`, async () => {
    const c = await RawClient.connect(hub.url);
    const started = Date.now();
    await c.nextIncludingPings((m) => m.type === 6, PING_BOUND_MS, 'a Ping');
    expect(Date.now() - started).toBeLessThan(PING_BOUND_MS);
    expect(c.received.filter((m) => m.type === 6)).toEqual([]); // the ping was taken; nothing odd queued
    await c.close();
  });

  it('MessagePack pings are [6]', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    const ping = await c.nextIncludingPings((m) => m.type === 6, PING_BOUND_MS, 'a Ping');
    expect(ping.raw).toEqual([6]);
    await c.close();
  });

  it('a Close message from the client makes the server close the WebSocket', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.close());
    const closed = await c.socketClosed();
    expect(closed.code).not.toBe(1006);
  });

  it('a closing hub sends Close with an error and allowReconnect: true, then closes the socket', async () => {
    const own = await startDiagHub({ keepAliveIntervalMs: KEEP_ALIVE_MS });
    const c = await RawClient.connect(own.url);
    const m = await RawClient.connect(own.url, 'messagepack');
    const closing = own.close();
    const { close, socket } = await c.expectClose();
    expect(close.type).toBe(7);
    expect(typeof close.error).toBe('string');
    // a shutdown is not a refusal: clients with automatic reconnect should come back
    expect(close.allowReconnect).toBe(true);
    expect(socket.code).not.toBe(1006);
    const mc = await m.expectClose();
    const raw = mc.close.raw as unknown[];
    expect(raw[0]).toBe(7);
    expect(typeof raw[1]).toBe('string');
    expect(raw[2]).toBe(true);
    await closing;
  });

  it('a connection aborted from the hub gets Close with that error and no allowReconnect', async () => {
    const c = await RawClient.connect(hub.url);
    const other = await RawClient.connect(hub.url);
    const id = String((await c.invoke('ConnectionId', [])).result);
    const diag = hub.signalr.hub('/diag');
    expect(diag, 'the /diag hub context').toBeDefined();
    diag!.abort(id, 'kicked by the operator');
    const { close } = await c.expectClose();
    expect(close.error).toBe('kicked by the operator');
    expect(close.raw).not.toHaveProperty('allowReconnect');
    expect((await other.invoke('Echo', ['unaffected'])).result).toBe('unaffected');
    await other.close();
  });
});
