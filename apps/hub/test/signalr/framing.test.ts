// Framing and hub protocol codecs: record separators and VarInt prefixes under every chunking,
// and message round trips through both protocols.
import { describe, expect, it } from 'vitest';
import { LengthPrefixedReader, RecordReader, lengthPrefixed, varIntLength } from '../../src/signalr/framing';
import type { HubMessage } from '../../src/signalr/messages';
import { jsonProtocol } from '../../src/signalr/protocols/json';
import { messagePackProtocol } from '../../src/signalr/protocols/messagepack';
import { sseFramer } from '../../src/signalr/transports/sse';
import { webSocketFramer } from '../../src/signalr/transports/websocket';

/** Deterministic PRNG (mulberry32) so chunk boundaries are random but reproducible. */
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

function chunks(data: Buffer, random: () => number): Buffer[] {
  const out: Buffer[] = [];
  let i = 0;
  while (i < data.length) {
    const n = 1 + Math.floor(random() * 7);
    out.push(data.subarray(i, i + n));
    i += n;
  }
  return out;
}

describe('RecordReader (JSON, 0x1E)', () => {
  const records = ['{"type":6}', '{"a":"b"}', '', '{"long":"' + 'x'.repeat(300) + '"}'];
  const stream = Buffer.from(records.map((r) => r + '\x1e').join(''));

  it('splits several records arriving in one chunk', () => {
    const got: string[] = [];
    new RecordReader(1024).feed(stream, (r) => got.push(r.toString()));
    expect(got).toEqual(records);
  });

  it.each([1, 2, 3, 42])('reassembles records split at random points (seed %i)', (seed) => {
    const reader = new RecordReader(1024);
    const got: string[] = [];
    for (const c of chunks(stream, rng(seed))) reader.feed(c, (r) => got.push(r.toString()));
    expect(got).toEqual(records);
    expect(reader.buffered).toBe(0);
  });

  it('handles a separator alone in its chunk and one byte at a time', () => {
    const reader = new RecordReader(1024);
    const got: string[] = [];
    for (const b of Buffer.from('{"x":1}\x1e{"y":2}\x1e')) reader.feed(Buffer.from([b]), (r) => got.push(r.toString()));
    expect(got).toEqual(['{"x":1}', '{"y":2}']);
  });

  it('refuses a record over the limit, complete or still buffering, naming the limit', () => {
    expect(() => new RecordReader(10).feed(Buffer.from('x'.repeat(11) + '\x1e'), () => undefined)).toThrow(
      /11 bytes exceeds the maximum message size of 10 bytes \(maximumReceiveMessageSize\)/,
    );
    const reader = new RecordReader(10);
    reader.feed(Buffer.from('x'.repeat(6)), () => undefined);
    expect(() => reader.feed(Buffer.from('x'.repeat(6)), () => undefined)).toThrow(/maximumReceiveMessageSize/);
    // Exactly at the limit is fine.
    const got: string[] = [];
    new RecordReader(10).feed(Buffer.from('y'.repeat(10) + '\x1e'), (r) => got.push(r.toString()));
    expect(got).toEqual(['y'.repeat(10)]);
  });
});

describe('LengthPrefixedReader (MessagePack, VarInt)', () => {
  it.each([
    [0, [0x00]],
    [127, [0x7f]],
    [128, [0x80, 0x01]],
    [300, [0xac, 0x02]],
    [16384, [0x80, 0x80, 0x01]],
  ])('writes the VarInt of %i as the spec shows', (size, bytes) => {
    const framed = lengthPrefixed(Buffer.alloc(size));
    expect([...framed.subarray(0, bytes.length)]).toEqual(bytes);
    expect(framed.length).toBe(size + bytes.length);
    expect(varIntLength(size)).toBe(bytes.length);
  });

  const payloads = [Buffer.from([1, 2, 3]), Buffer.alloc(0), Buffer.alloc(200, 7), Buffer.alloc(20000, 9)];
  const stream = Buffer.concat(payloads.map((p) => lengthPrefixed(p)));

  it('splits several messages arriving in one chunk', () => {
    const got: Buffer[] = [];
    new LengthPrefixedReader(1 << 20).feed(stream, (m) => got.push(Buffer.from(m)));
    expect(got).toEqual(payloads);
  });

  it.each([5, 6, 7, 1234])('reassembles messages and prefixes split at random points (seed %i)', (seed) => {
    const reader = new LengthPrefixedReader(1 << 20);
    const got: Buffer[] = [];
    for (const c of chunks(stream, rng(seed))) reader.feed(c, (m) => got.push(Buffer.from(m)));
    expect(got).toEqual(payloads);
    expect(reader.buffered).toBe(0);
  });

  it('refuses a declared size over the limit before the body arrives', () => {
    const reader = new LengthPrefixedReader(100);
    expect(() => reader.feed(Buffer.from([0xe9, 0x07]), () => undefined)).toThrow(
      /1001 bytes exceeds the maximum message size of 100 bytes/,
    );
  });

  it('refuses a prefix longer than 5 bytes', () => {
    expect(() => new LengthPrefixedReader(100).feed(Buffer.from([0x80, 0x80, 0x80, 0x80, 0x80, 0x01]), () => undefined)).toThrow(
      /more than 5 VarInt bytes/,
    );
  });
});

const messages: HubMessage[] = [
  { type: 1, target: 'Echo', arguments: [{ a: [1, 'b', null] }] },
  { type: 1, invocationId: '7', target: 'Sum', arguments: [], streamIds: ['0'] },
  { type: 2, invocationId: '7', item: { x: 1.5 } },
  { type: 3, invocationId: '7', hasResult: true, result: [1, 2] },
  { type: 3, invocationId: '8', hasResult: false },
  { type: 3, invocationId: '9', error: 'boom', hasResult: false },
  { type: 4, invocationId: '10', target: 'Counter', arguments: [3, 5] },
  { type: 5, invocationId: '10' },
  { type: 6 },
  { type: 7, error: 'bye', allowReconnect: true },
  { type: 8, sequenceId: 12 },
  { type: 9, sequenceId: 13 },
];

describe.each([jsonProtocol, messagePackProtocol])('$name protocol', (protocol) => {
  it('round-trips every message type through write and a chunked reader', () => {
    const stream = Buffer.concat(messages.map((m) => protocol.write(m)));
    const reader = protocol.createReader(1 << 16);
    const got: HubMessage[] = [];
    for (const c of chunks(stream, rng(99))) reader.feed(c, (m) => got.push(m));
    expect(got.length).toBe(messages.length);
    got.forEach((m, i) => expect(m).toMatchObject(messages[i] as object));
  });

  it('names the field of an invalid message', () => {
    const reader = protocol.createReader(1 << 16);
    const bad =
      protocol.name === 'json'
        ? Buffer.from('{"type":1,"target":5,"arguments":[]}\x1e')
        : lengthPrefixed(Buffer.from([0x95, 0x01, 0x80, 0xc0, 0x05, 0x90]));
    expect(() => reader.feed(bad, () => undefined)).toThrow(/'target' must be a string/);
  });

  it('ignores message types it does not know', () => {
    const reader = protocol.createReader(1 << 16);
    const got: HubMessage[] = [];
    const unknown = protocol.name === 'json' ? Buffer.from('{"type":99}\x1e') : lengthPrefixed(Buffer.from([0x91, 0x63]));
    reader.feed(Buffer.concat([unknown, protocol.write({ type: 6 })]), (m) => got.push(m));
    expect(got).toEqual([{ type: 6 }]);
  });
});

describe('JSON output', () => {
  it('never carries a headers field and omits absent optional fields', () => {
    for (const m of messages) {
      const text = jsonProtocol.write(m).toString();
      expect(text.endsWith('\x1e')).toBe(true);
      expect(text).not.toContain('headers');
    }
    expect(jsonProtocol.write({ type: 1, target: 'X', arguments: [] }).toString()).toBe(
      '{"type":1,"target":"X","arguments":[]}\x1e',
    );
    expect(jsonProtocol.write({ type: 3, invocationId: '1', hasResult: false }).toString()).toBe(
      '{"type":3,"invocationId":"1"}\x1e',
    );
  });
});

describe('Server-Sent Events framing', () => {
  it('wraps one line in one data field, and splits a multi-line payload over several', () => {
    expect(sseFramer.frame(Buffer.from('{"type":6}\x1e'), false).toString()).toBe('data: {"type":6}\x1e\n\n');
    expect(sseFramer.frame(Buffer.from('a\nb\r\nc'), false).toString()).toBe('data: a\ndata: b\ndata: c\n\n');
  });
});

describe('WebSocket framing', () => {
  it('is built by ws itself (WebSocket.Sender.frame exists in the ws installed here)', () => {
    expect(webSocketFramer).toBeDefined();
  });

  it.each([
    [0, [0x81, 0]],
    [125, [0x81, 125]],
    [126, [0x81, 126, 0, 126]],
    [65535, [0x81, 126, 0xff, 0xff]],
    [65536, [0x81, 127, 0, 0, 0, 0, 0, 1, 0, 0]],
  ])('frames a %i-byte text payload with the RFC 6455 header', (n, header) => {
    const payload = Buffer.alloc(n, 0x61);
    const frame = webSocketFramer!.frame(payload, false);
    expect([...frame.subarray(0, header.length)]).toEqual(header);
    expect(frame.length).toBe(header.length + n);
    expect(frame.subarray(header.length).equals(payload)).toBe(true);
  });

  it('uses the binary opcode for binary payloads', () => {
    expect(webSocketFramer!.frame(Buffer.from([1, 2]), true)[0]).toBe(0x82);
  });
});
