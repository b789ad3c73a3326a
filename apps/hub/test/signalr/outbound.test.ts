// The per-connection outbound queue (order, coalescing, bounds) and the stateful replay buffer.
import { describe, expect, it } from 'vitest';
import { Outbound, OutboundQueue, ReplayBuffer } from '../../src/signalr/outbound';
import { jsonProtocol } from '../../src/signalr/protocols/json';
import { messagePackProtocol } from '../../src/signalr/protocols/messagepack';
import { sseFramer } from '../../src/signalr/transports/sse';

const msg = (n: number, key?: string) => new Outbound({ type: 1, target: 'M', arguments: [n] }, key);
const value = (o: Outbound | undefined) => (o?.message as { arguments: number[] }).arguments[0];

describe('OutboundQueue', () => {
  it('keeps order', () => {
    const q = new OutboundQueue(10, 10);
    for (let i = 0; i < 5; i++) q.push(msg(i));
    const got = [];
    while (q.length) got.push(value(q.shift()));
    expect(got).toEqual([0, 1, 2, 3, 4]);
  });

  it('replaces a queued coalescible message in place with the newer one', () => {
    const q = new OutboundQueue(10, 10);
    expect([q.push(msg(0)), q.push(msg(1, 'a')), q.push(msg(2)), q.push(msg(3, 'a')), q.push(msg(4, 'b'))]).toEqual([
      'ok',
      'ok',
      'ok',
      'coalesced',
      'ok',
    ]);
    expect(q.length).toBe(4);
    const got = [];
    while (q.length) got.push(value(q.shift()));
    expect(got).toEqual([0, 3, 2, 4]);
    // Once sent, a key queues anew.
    q.push(msg(5, 'a'));
    expect(value(q.shift())).toBe(5);
  });

  it('reports overflow past the plain bound, and past the key bound, without growing', () => {
    const q = new OutboundQueue(3, 2);
    expect([q.push(msg(0)), q.push(msg(1)), q.push(msg(2)), q.push(msg(3))]).toEqual(['ok', 'ok', 'ok', 'overflow']);
    expect(q.length).toBe(3);
    expect([q.push(msg(4, 'a')), q.push(msg(5, 'b')), q.push(msg(6, 'c')), q.push(msg(7, 'a'))]).toEqual([
      'ok',
      'ok',
      'overflow',
      'coalesced',
    ]);
  });

  it('keeps coalesce positions right across compaction', () => {
    const q = new OutboundQueue(100_000, 10);
    for (let i = 0; i < 3000; i++) q.push(msg(i));
    q.push(msg(-1, 'k'));
    for (let i = 0; i < 2500; i++) q.shift();
    q.push(msg(-2, 'k'));
    const rest = [];
    while (q.length) rest.push(value(q.shift()));
    expect(rest.length).toBe(501);
    expect(rest.at(-1)).toBe(-2);
  });
});

describe('Outbound', () => {
  it('serializes once per protocol and framing, however many times it is asked', () => {
    const out = msg(1);
    const a = out.bytes(jsonProtocol, undefined);
    expect(out.bytes(jsonProtocol, undefined)).toBe(a);
    const b = out.bytes(messagePackProtocol, undefined);
    expect(out.bytes(messagePackProtocol, undefined)).toBe(b);
    const c = out.bytes(jsonProtocol, sseFramer);
    expect(out.bytes(jsonProtocol, sseFramer)).toBe(c);
    expect(c.toString()).toBe('data: ' + a.toString() + '\n\n');
  });
});

describe('ReplayBuffer', () => {
  const b = (n: number) => Buffer.alloc(n);

  it('numbers messages from 1, drops acknowledged ones and announces the first unacknowledged id', () => {
    const r = new ReplayBuffer(1000);
    expect(r.firstSequenceId()).toBe(1);
    r.push(b(10));
    r.push(b(10));
    r.push(b(10));
    r.ack(2);
    expect(r.pending().map((e) => e.seq)).toEqual([3]);
    expect(r.firstSequenceId()).toBe(3);
    r.ack(3);
    expect(r.firstSequenceId()).toBe(4);
    expect(r.bytes).toBe(0);
    expect(r.canReplay()).toBe(true);
  });

  it('evicts the oldest past its size and then refuses to replay until the gap is acknowledged', () => {
    const r = new ReplayBuffer(25);
    r.push(b(10));
    r.push(b(10));
    r.push(b(10)); // evicts 1
    expect(r.pending().map((e) => e.seq)).toEqual([2, 3]);
    expect(r.canReplay()).toBe(false);
    r.ack(1);
    expect(r.canReplay()).toBe(true);
  });
});
