// Bad input after the handshake, in both hub protocols: each gets a clear answer (a Close message
// with an error, or a Completion with an error) and never disturbs another connection.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { encode } from '@msgpack/msgpack';
import { RawClient } from './raw-client';
import { jsonRecord, lengthPrefixed, msgpackMessage, varInt, write } from './wire';
import { expectStillServes, startDiagHub, type TestHub } from './hub';

const MAX_MESSAGE = 4096;

let hub: TestHub;
let witness: RawClient;
let msgpackWitness: RawClient;

beforeAll(async () => {
  hub = await startDiagHub({ maximumReceiveMessageSize: MAX_MESSAGE });
  witness = await RawClient.connect(hub.url);
  msgpackWitness = await RawClient.connect(hub.url, 'messagepack');
});

afterAll(async () => {
  await witness?.close();
  await msgpackWitness?.close();
  await hub?.close();
});

async function bothWitnessesServe(): Promise<void> {
  await expectStillServes(witness);
  await expectStillServes(msgpackWitness);
}

describe('JSON protocol errors close the connection with a Close message naming the problem', () => {
  it('invalid JSON', async () => {
    const c = await RawClient.connect(hub.url);
    c.send('{"type":1,"target":\x1e');
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/json/i);
    await bothWitnessesServe();
  });

  it('a JSON value that is not an object', async () => {
    const c = await RawClient.connect(hub.url);
    c.send('[1,2,3]\x1e');
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/object/i);
    await bothWitnessesServe();
  });

  it('a missing type', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(jsonRecord({ target: 'Echo', arguments: [1] }));
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/type/);
    await bothWitnessesServe();
  });

  it('an invocation whose target is not a string names the field', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(jsonRecord({ type: 1, invocationId: '1', target: 42, arguments: [] }));
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/target/);
    await bothWitnessesServe();
  });

  it('an invocation whose arguments are not an array names the field', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(jsonRecord({ type: 1, invocationId: '1', target: 'Echo', arguments: 'x' }));
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/arguments/);
    await bothWitnessesServe();
  });

  it('a JSON message larger than the maximum message size names the limit', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.invocation('1', 'Echo', ['x'.repeat(MAX_MESSAGE * 2)]));
    const { close } = await c.expectClose();
    expect(close.error).toMatch(new RegExp(String(MAX_MESSAGE)));
    expect(close.error).toMatch(/maximum|size|limit/i);
    await bothWitnessesServe();
  });

  it('an endless record with no separator is cut at the limit, not buffered forever', async () => {
    const c = await RawClient.connect(hub.url);
    c.send('{"type":1,"target":"Echo","arguments":["' + 'y'.repeat(MAX_MESSAGE + 100));
    const { close } = await c.expectClose();
    expect(close.error).toMatch(new RegExp(String(MAX_MESSAGE)));
    await bothWitnessesServe();
  });

  it('a message just under the limit is accepted', async () => {
    const c = await RawClient.connect(hub.url);
    const text = 'z'.repeat(MAX_MESSAGE - 200);
    const done = await c.invoke('Echo', [text]);
    expect(done.result).toBe(text);
    await c.close();
  });
});

describe('MessagePack protocol errors', () => {
  it('bytes that are not MessagePack', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(lengthPrefixed(Buffer.from([0xc1, 0xc1, 0xc1])), true); // 0xc1 is never used in MessagePack
    const { close } = await c.expectClose();
    expect(typeof close.error).toBe('string');
    expect(close.error).toMatch(/messagepack|msgpack|invalid|decode/i);
    await bothWitnessesServe();
  });

  it('a message that is not an array', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(lengthPrefixed(encode({ type: 1 })), true);
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/array/i);
    await bothWitnessesServe();
  });

  it('an invocation with too few elements', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(msgpackMessage([1, {}]), true);
    const { close } = await c.expectClose();
    expect(typeof close.error).toBe('string');
    await bothWitnessesServe();
  });

  it('a length prefix longer than five bytes', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(Buffer.from([0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]), true);
    const { close } = await c.expectClose();
    expect(typeof close.error).toBe('string');
    await bothWitnessesServe();
  });

  // What the hub's decoder leaves to the reference decoder, each over a socket: a Close naming the problem.
  const refusals: [string, Buffer, RegExp][] = [
    ['nesting past the limit', Buffer.from([0x96, 0x01, 0x80, 0xc0, 0xa4, ...Buffer.from('Echo'), ...Array<number>(64).fill(0x91), 0x90, 0x90]), /nested deeper than 64 levels.*MAX_JSON_DEPTH/],
    ['an array declaring 2^32 - 1 elements', Buffer.from([0x96, 0x01, 0x80, 0xc0, 0xa4, ...Buffer.from('Echo'), 0xdd, 0xff, 0xff, 0xff, 0xff, 0x01]), /Invalid MessagePack message: (Insufficient data|Offset is outside)/],
    ['a map key that is not a string or number', Buffer.from([0x96, 0x01, 0x80, 0xc0, 0xa4, ...Buffer.from('Echo'), 0x91, 0x81, 0xc0, 0x01, 0x90]), /The type of key must be string or number/],
    ['a __proto__ key', Buffer.from([0x96, 0x01, 0x80, 0xc0, 0xa4, ...Buffer.from('Echo'), 0x91, 0x81, 0xa9, ...Buffer.from('__proto__'), 0x01, 0x90]), /The key __proto__ is not allowed/],
    ['bytes after the message', Buffer.from([...encode([6]), 0x01]), /Extra 1 of 3 byte\(s\)/],
    ['a timestamp of a wrong size', Buffer.from([0x96, 0x01, 0x80, 0xc0, 0xa4, ...Buffer.from('Echo'), 0x91, 0xd5, 0xff, 0x00, 0x00, 0x90]), /Unrecognized data size for timestamp/],
  ];
  for (const [what, body, error] of refusals) {
    it(`${what}: a Close naming it, the others go on`, async () => {
      const c = await RawClient.connect(hub.url, 'messagepack');
      c.send(lengthPrefixed(body), true);
      const { close } = await c.expectClose();
      expect(close.error).toMatch(error);
      await bothWitnessesServe();
    });
  }

  it('64 levels of nesting are taken and echoed', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    // [1, {}, "1", "Echo", [x]] with x 62 levels deep: the message itself is 64 levels.
    let x: unknown = [];
    for (let i = 0; i < 61; i++) x = [x];
    c.send(msgpackMessage([1, {}, '1', 'Echo', [x]]), true);
    const done = await c.next((m) => m.type === 3);
    expect(done.result).toEqual(x);
    await c.close();
  });

  it('a length prefix announcing more than the maximum message size names the limit', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(Buffer.concat([varInt(MAX_MESSAGE * 10), Buffer.alloc(16)]), true);
    const { close } = await c.expectClose();
    expect(close.error).toMatch(new RegExp(String(MAX_MESSAGE)));
    await bothWitnessesServe();
  });
});

describe('unknown message types', () => {
  it('JSON: an unknown numeric type is ignored (as the spec asks) and the connection goes on', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(jsonRecord({ type: 99, something: true }));
    const done = await c.invoke('Echo', ['after 99']);
    expect(done.result).toBe('after 99');
    expect(c.isOpen).toBe(true);
    await c.close();
    await bothWitnessesServe();
  });

  it('MessagePack: an unknown numeric type is ignored and the connection goes on', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    c.send(msgpackMessage([99, {}, 'x']), true);
    const done = await c.invoke('Echo', ['after 99']);
    expect(done.result).toBe('after 99');
    await c.close();
    await bothWitnessesServe();
  });

  it('a type that is not a number closes with an error naming type', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(jsonRecord({ type: 'invocation', target: 'Echo', arguments: [] }));
    const { close } = await c.expectClose();
    expect(close.error).toMatch(/type/);
    await bothWitnessesServe();
  });
});

describe('invocation errors answer with a Completion and keep the connection', () => {
  for (const protocol of ['json', 'messagepack'] as const) {
    it(`${protocol}: unknown method`, async () => {
      const c = await RawClient.connect(hub.url, protocol);
      const done = await c.invoke('NoSuchMethod', [1]);
      expect(done.error).toMatch(/NoSuchMethod/);
      expect(done.result).toBeUndefined();
      expect((await c.invoke('Echo', ['ok'])).result).toBe('ok');
      await c.close();
      await bothWitnessesServe();
    });

    it(`${protocol}: too many arguments names both counts`, async () => {
      const c = await RawClient.connect(hub.url, protocol);
      const done = await c.invoke('Echo', [1, 2]);
      expect(done.error).toMatch(/\b1\b/);
      expect(done.error).toMatch(/\b2\b/);
      expect(done.error).toMatch(/argument/i);
      expect((await c.invoke('Echo', ['ok'])).result).toBe('ok');
      await c.close();
      await bothWitnessesServe();
    });

    it(`${protocol}: too few arguments names both counts`, async () => {
      const c = await RawClient.connect(hub.url, protocol);
      const done = await c.invoke('Counter', [3]);
      // Counter is a streaming method: invoked non-streaming it may be refused for that; either way an error.
      expect(typeof done.error).toBe('string');
      const sendToGroup = await c.invoke('SendToGroup', ['g']);
      expect(sendToGroup.error).toMatch(/\b1\b/);
      expect(sendToGroup.error).toMatch(/\b2\b/);
      await c.close();
      await bothWitnessesServe();
    });

    it(`${protocol}: a method that throws answers with its message`, async () => {
      const c = await RawClient.connect(hub.url, protocol);
      const done = await c.invoke('Throw', ['the reason is 7']);
      expect(done.error).toMatch(/the reason is 7/);
      await c.close();
      await bothWitnessesServe();
    });
  }

  it('a non-blocking invocation (no invocationId) of an unknown method gets no answer and no close', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.invocation(undefined, 'NoSuchMethod', []));
    const done = await c.invoke('Echo', ['after']);
    expect(done.result).toBe('after');
    expect(c.received.filter((m) => m.type === 3 || m.type === 7)).toEqual([]);
    await c.close();
  });

  it('StreamInvocation of an unknown method completes with an error', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.streamInvocation('s1', 'NoSuchStream', []));
    const done = await c.next((m) => m.type === 3 && m.invocationId === 's1');
    expect(done.error).toMatch(/NoSuchStream/);
    await c.close();
    await bothWitnessesServe();
  });
});

describe('abrupt disconnects', () => {
  /** Half of a masked WebSocket text frame: the header promises 100 bytes, 10 arrive. */
  function halfFrame(): Buffer {
    const header = Buffer.from([0x81, 0x80 | 100, 1, 2, 3, 4]);
    return Buffer.concat([header, Buffer.alloc(10, 0x41)]);
  }

  it('TCP destroyed in the middle of a WebSocket frame', async () => {
    const c = await RawClient.connect(hub.url);
    await c.flush();
    c.socket.write(halfFrame(), () => c.socket.destroy());
    await c.socketClosed();
    await bothWitnessesServe();
    // the server must not choke on sending to the gone connection either
    const id = witness.newId();
    witness.send(write.json.invocation(id, 'Broadcast', ['after a reset']));
    const b = await witness.next((m) => m.type === 1 && m.target === 'Broadcast');
    expect(b.arguments).toEqual(['after a reset']);
    await witness.next((m) => m.type === 3 && m.invocationId === id);
    await msgpackWitness.next((m) => m.type === 1 && m.target === 'Broadcast');
  });

  it('TCP destroyed in the middle of a JSON record', async () => {
    const c = await RawClient.connect(hub.url);
    c.send('{"type":1,"invocationId":"1","target":"Ec');
    await c.flush();
    c.socket.destroy();
    await c.socketClosed();
    await bothWitnessesServe();
  });

  it('TCP destroyed while a stream is running to the client', async () => {
    const c = await RawClient.connect(hub.url);
    c.send(write.json.streamInvocation('s', 'Counter', [1000, 5]));
    await c.next((m) => m.type === 2 && m.invocationId === 's');
    c.socket.destroy();
    await c.socketClosed();
    await bothWitnessesServe();
  });

  it('TCP destroyed before the handshake', async () => {
    const c = await RawClient.open(hub.url);
    c.send('{"protocol":"json","ver');
    await c.flush();
    c.socket.destroy();
    await c.socketClosed();
    await bothWitnessesServe();
  });

  it('many abrupt disconnects in a row leave the hub serving, and no connection behind', async () => {
    const diag = hub.signalr.hub('/diag')!;
    const before = new Set(diag.connectionIds());
    for (let i = 0; i < 20; i++) {
      const c = await RawClient.connect(hub.url, i % 2 === 0 ? 'json' : 'messagepack');
      if (i % 3 === 0) c.socket.write(halfFrame(), () => c.socket.destroy());
      else c.socket.destroy();
      await c.socketClosed();
    }
    await bothWitnessesServe();
    // the hub notices each reset (TCP close) and forgets the connection; bounded wait
    const deadline = Date.now() + 5_000;
    let leftover = diag.connectionIds().filter((id) => !before.has(id));
    while (leftover.length > 0 && Date.now() < deadline) {
      await new Promise<void>((resolve) => setTimeout(resolve, 20));
      leftover = diag.connectionIds().filter((id) => !before.has(id));
    }
    expect(leftover).toEqual([]);
    expect(diag.connectionIds()).toEqual(expect.arrayContaining([...before]));
  });
});
