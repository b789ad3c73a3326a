// The backplane's wire format (unit): every message kind round-trips, and what is not a backplane
// message is refused with the field named, so a stray publisher cannot crash a hub.
import { encode } from '@msgpack/msgpack';
import { describe, expect, it } from 'vitest';
import { Kind, decode, encodeAck, encodeGroup, encodeInvoke, encodeResult, encodeSend } from '../../src/signalr/backplane/codec';

describe('backplane codec', () => {
  it('round-trips sends to every target kind with args, exclusions and coalesce keys', () => {
    const args = [{ a: [1, 2.5, null, 'ü'], nested: { t: true } }, 'x', -3];
    const targets = [
      { kind: 'all' as const },
      { kind: 'all' as const, except: new Set(['c1', 'c2']) },
      { kind: 'groups' as const, names: ['g'], except: new Set(['c3']) },
      { kind: 'groups' as const, names: ['g', 'h'] },
      { kind: 'connections' as const, ids: ['c1'] },
      { kind: 'users' as const, ids: ['ana', 'bo'] },
    ];
    for (const target of targets) {
      const m = decode(encodeSend('srv', target, 'M', args, target.kind === 'all' ? 'key' : undefined));
      expect(m).toEqual({ kind: Kind.Send, origin: 'srv', target, method: 'M', args, coalesceKey: target.kind === 'all' ? 'key' : undefined });
    }
  });

  it('round-trips group changes, acks, invocations and results', () => {
    expect(decode(encodeGroup('srv', 7, 'c1', 'g', true))).toEqual({ kind: Kind.Group, origin: 'srv', requestId: 7, connectionId: 'c1', group: 'g', add: true });
    expect(decode(encodeAck(7, false))).toEqual({ kind: Kind.Ack, requestId: 7, found: false });
    expect(decode(encodeInvoke('srv', 8, 'c1', 'Ask', [1], 1500))).toEqual({ kind: Kind.Invoke, origin: 'srv', requestId: 8, connectionId: 'c1', method: 'Ask', args: [1], timeoutMs: 1500 });
    expect(decode(encodeResult(8, undefined, true, { answer: 42 }))).toEqual({ kind: Kind.Result, requestId: 8, error: undefined, hasResult: true, result: { answer: 42 } });
    expect(decode(encodeResult(8, 'no', false, undefined))).toMatchObject({ error: 'no', hasResult: false });
  });

  it('refuses what is not a backplane message, naming the field', () => {
    expect(() => decode(Buffer.from('not msgpack at all'))).toThrow();
    expect(() => decode(encode({ a: 1 }))).toThrow('not an array');
    expect(() => decode(encode([99]))).toThrow('unknown kind 99');
    expect(() => decode(encode([Kind.Send, 'srv', 0, null, null, 5, [], null]))).toThrow("'method' must be a string");
    expect(() => decode(encode([Kind.Send, 'srv', 9, null, null, 'M', [], null]))).toThrow('unknown target kind 9');
    expect(() => decode(encode([Kind.Send, 'srv', 1, 'g', null, 'M', [], null]))).toThrow("'names' must be an array of strings");
    expect(() => decode(encode([Kind.Invoke, 'srv', 1, 'c', 'Ask', [], -1]))).toThrow("'timeoutMs' must be a positive number");
  });
});
