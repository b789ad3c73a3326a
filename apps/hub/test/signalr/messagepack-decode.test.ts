import { describe, expect, it } from 'vitest';
import { Encoder, ExtData, encode } from '@msgpack/msgpack';
import { rng } from '@cam/testing';
import { MAX_JSON_DEPTH } from '../../src/signalr/protocols/json';
import { NOT_TAKEN, decodeMessagePack } from '../../src/signalr/protocols/messagepack-decode';
import { decodeMessagePackReference, decodeMessagePackValue, parseMessagePackMessage } from '../../src/signalr/protocols/messagepack';
import { ProtocolError } from '../../src/signalr/errors';

// The hub's MessagePack decoder must give exactly what the reference decoder (@msgpack/msgpack and
// the depth walk) gives: the same value, or the same ProtocolError. Hand-made edges first, then
// seeded random values and seeded corruptions of them, each compared with the reference.

type Outcome = { value: unknown } | { error: string };

function outcome(f: () => unknown): Outcome {
  try {
    return { value: f() };
  } catch (e) {
    expect(e).toBeInstanceOf(ProtocolError);
    return { error: (e as Error).message };
  }
}

/** Equal values: same prototypes, same own keys in the same order, Object.is for scalars, same bytes. */
function same(a: unknown, b: unknown): boolean {
  if (typeof a !== 'object' || a === null || typeof b !== 'object' || b === null) return Object.is(a, b);
  if (Object.getPrototypeOf(a) !== Object.getPrototypeOf(b)) return false;
  if (a instanceof Date) return Object.is(a.getTime(), (b as Date).getTime());
  if (ArrayBuffer.isView(a)) return Buffer.compare(a as Uint8Array, b as Uint8Array) === 0;
  const ka = Object.keys(a);
  const kb = Object.keys(b);
  if (ka.length !== kb.length || (Array.isArray(a) && a.length !== (b as unknown[]).length)) return false;
  return ka.every((k, i) => k === kb[i] && same((a as Record<string, unknown>)[k], (b as Record<string, unknown>)[k]));
}

function expectSameAsReference(bytes: Uint8Array): Outcome {
  const got = outcome(() => decodeMessagePackValue(Buffer.from(bytes)));
  const want = outcome(() => decodeMessagePackReference(Buffer.from(bytes)));
  if ('error' in want) expect(got).toStrictEqual(want);
  else expect(same('value' in got ? got.value : got, want.value), `${Buffer.from(bytes).toString('hex')}: ${JSON.stringify(got)}`).toBe(true);
  return got;
}

const b = (...bytes: number[]) => Buffer.from(bytes);

/** `levels` arrays, one inside the other, around `inner`. */
function nested(levels: number, inner: number[] = [0x90]): Buffer {
  return Buffer.from([...Array<number>(levels - 1).fill(0x91), ...inner]);
}

describe('MessagePack decoder: edges', () => {
  it('decodes a plain value itself, with no second decoding', () => {
    const bytes = Buffer.from(encode([1, {}, null, 'PublishStates', [{ states: [{ id: 'a-1', seq: 1, position: [0.5, -2, 3] }] }], []]));
    expect(decodeMessagePack(bytes, MAX_JSON_DEPTH)).toStrictEqual([1, {}, null, 'PublishStates', [{ states: [{ id: 'a-1', seq: 1, position: [0.5, -2, 3] }] }], []]);
  });

  it('nesting: 64 levels pass, 65 are refused naming MAX_JSON_DEPTH (arrays, maps, ext values)', () => {
    expect(expectSameAsReference(nested(MAX_JSON_DEPTH))).toHaveProperty('value');
    expect(decodeMessagePack(nested(MAX_JSON_DEPTH), MAX_JSON_DEPTH)).not.toBe(NOT_TAKEN);
    for (const inner of [[0x90], [0x80], [0x81, 0xa1, 0x6b, 0x01], [0xd4, 0x05, 0x00], [0xd6, 0xff, 0, 0, 0, 1]]) {
      const deep = expectSameAsReference(nested(MAX_JSON_DEPTH + 1, inner));
      expect(deep).toStrictEqual({ error: expect.stringContaining(`nested deeper than ${MAX_JSON_DEPTH} levels`) });
      expect((deep as { error: string }).error).toContain('MAX_JSON_DEPTH');
    }
    // Scalars at level 65 are no deeper level.
    expect(expectSameAsReference(nested(MAX_JSON_DEPTH, [0x91, 0x01]).subarray(1))).toHaveProperty('value');
    // Far deeper than the limit: refused without recursing through all of it.
    expect(expectSameAsReference(Buffer.alloc(200_000, 0x91))).toHaveProperty('error');
  });

  it('huge declared lengths are refused at once (nothing is allocated for them)', () => {
    const huge = [0xff, 0xff, 0xff, 0xff];
    for (const head of [0xdd, 0xdf, 0xdb, 0xc6, 0xc9]) {
      const bytes = b(0x92, 0x01, head, ...huge, 0x01, 0x02);
      expect(decodeMessagePack(bytes, MAX_JSON_DEPTH)).toBe(NOT_TAKEN);
      expect(expectSameAsReference(bytes)).toStrictEqual({ error: expect.stringMatching(/^Invalid MessagePack message: (Insufficient data|Offset is outside the bounds)/) });
    }
    expect(expectSameAsReference(b(0xdc, 0xff, 0xff, 0x01))).toStrictEqual({ error: expect.stringMatching(/Insufficient data|outside the bounds/) });
  });

  it('malformed bytes get the reference error: each kind', () => {
    const cases: [Buffer, RegExp][] = [
      [b(0xc1), /Unrecognized type byte: 0xc1/],
      [b(0x93, 0x01, 0x02), /Insufficient data|outside the bounds/],
      [b(0xa5, 0x61, 0x62), /Insufficient data|outside the bounds/],
      [b(0xcb, 0x00, 0x00), /Insufficient data|outside the bounds/],
      [b(0x91, 0x01, 0x02, 0x03), /Extra 2 of 4 byte\(s\) found at buffer\[2\]/],
      [b(0x81, 0xc0, 0x01), /The type of key must be string or number but object/],
      [b(0x81, 0x91, 0x01, 0x01), /The type of key must be string or number but object/],
      [b(0x81, 0xc3, 0x01), /The type of key must be string or number but boolean/],
      [Buffer.from([0x81, 0xa9, ...Buffer.from('__proto__'), 0x80]), /The key __proto__ is not allowed/],
      [b(0xd5, 0xff, 0x00, 0x00), /Unrecognized data size for timestamp/],
      [b(), /Insufficient data|outside the bounds/],
    ];
    for (const [bytes, error] of cases) {
      expect(decodeMessagePack(bytes, MAX_JSON_DEPTH), bytes.toString('hex')).toBe(NOT_TAKEN);
      const got = expectSameAsReference(bytes);
      expect(got, bytes.toString('hex')).toStrictEqual({ error: expect.stringMatching(error) });
      expect((got as { error: string }).error).toMatch(/^Invalid MessagePack message: /);
    }
  });

  it('values as the reference gives them: bin is a view, 64-bit ints are numbers, ext types, number keys', () => {
    const u64 = b(0xcf, 0x00, 0x20, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01); // 2^53 + 1 rounds
    const i64 = b(0xd3, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xfe);
    const f32 = b(0xca, 0x3f, 0xc0, 0x00, 0x00);
    const bin = b(0xc4, 0x03, 0x01, 0x02, 0x03);
    const timestamp = Buffer.from(encode(new Date(Date.UTC(2026, 11, 17, 13, 0, 0, 250))));
    const ext = b(0xd5, 0x07, 0xaa, 0xbb);
    const numberKeys = b(0x83, 0x01, 0xa1, 0x61, 0xcb, 0x3f, 0xf8, 0, 0, 0, 0, 0, 0, 0xa1, 0x62, 0xff, 0xa1, 0x63);
    expect(expectSameAsReference(u64)).toStrictEqual({ value: 2 ** 53 });
    expect(expectSameAsReference(i64)).toStrictEqual({ value: -2 });
    expect(expectSameAsReference(f32)).toStrictEqual({ value: 1.5 });
    const binValue = (expectSameAsReference(bin) as { value: Uint8Array }).value;
    expect(binValue).toBeInstanceOf(Uint8Array);
    expect([...binValue]).toEqual([1, 2, 3]);
    expect((expectSameAsReference(timestamp) as { value: Date }).value.toISOString()).toBe('2026-12-17T13:00:00.250Z');
    expect((expectSameAsReference(ext) as { value: ExtData }).value).toStrictEqual(new ExtData(7, b(0xaa, 0xbb)));
    expect(expectSameAsReference(numberKeys)).toStrictEqual({ value: { 1: 'a', 1.5: 'b', '-1': 'c' } });
  });

  it('strings: invalid UTF-8, a byte order mark, non-ASCII and long ones come out as the reference has them', () => {
    const str = (bytes: number[]) => Buffer.from([0xd9, bytes.length, ...bytes]);
    for (const bytes of [
      [0x61, 0xff, 0x62],
      [0xc3],
      [0xed, 0xa0, 0x80],
      [0xf4, 0x90, 0x80, 0x80],
      [0xc0, 0xaf],
      [0xef, 0xbb, 0xbf, 0x61],
      [...Buffer.from('Zürich ✈ 🚁')],
      [...Buffer.from('x'.repeat(250))],
      [0xef, 0xbb, 0xbf, ...Buffer.from('y'.repeat(220))],
    ]) {
      expectSameAsReference(str(bytes));
      expectSameAsReference(Buffer.from([0x81, ...str(bytes), 0x01])); // as a key
    }
  });

  it('the string cache: more distinct strings than it holds, and near-identical ones, stay exact', () => {
    const strings = Array.from({ length: 40_000 }, (_, i) => `agent-${i}`);
    strings.push('ab', 'ba', 'a\u0000', 'aa', 'x'.repeat(32), 'x'.repeat(31) + 'y');
    for (let round = 0; round < 2; round++) {
      const bytes = Buffer.from(encode(strings));
      expect(decodeMessagePack(bytes, MAX_JSON_DEPTH)).toStrictEqual(strings);
      const keyed = Object.fromEntries(strings.slice(0, 5_000).map((s, i) => [s, i]));
      expect(decodeMessagePack(Buffer.from(encode(keyed)), MAX_JSON_DEPTH)).toStrictEqual(keyed);
    }
  });

  it('repeated layouts (shapes with builders) give what the keyed stores give, and any change of layout too', () => {
    const state = (i: number) => ({ id: `a-${i}`, seq: i, t: i / 10, position: [i, 2.5, 3], velocity: [0, 0, 0], attitude: [0, 0, 1], mode: 'hold' });
    const variants: unknown[] = [
      { ...state(1), extra: 1 },
      { seq: 1, id: 'a-1', t: 0, position: [], velocity: [], attitude: [], mode: 'x' }, // same keys, other order
      { id: 'a-1', seq: 1, t: 0, position: [], velocity: [], attitude: [], mode2: 'x' }, // one key differs
      { id: 'a-1', seq: 1, t: 0, position: [], velocity: [], attitude: [], 'mödé': 'x' }, // non-ASCII key
      { 1: 'a', id: 'b', 0: 'c', seq: 1, t: 0, position: [], velocity: [] },
      { id: { id: { id: 1 } }, seq: 1, t: 0, position: [], velocity: [], attitude: [], mode: null },
    ];
    for (let round = 0; round < 3; round++) {
      const batch: unknown[] = Array.from({ length: 300 }, (_, i) => state(i));
      batch.splice(150 + round, 0, ...variants);
      const bytes = Buffer.from(encode([1, {}, null, 'PublishStates', [{ states: batch }], []]));
      expect(decodeMessagePack(bytes, MAX_JSON_DEPTH)).not.toBe(NOT_TAKEN);
      expectSameAsReference(bytes);
    }
    // Duplicate keys (the last value wins, at the first key's place) and a key written as str8.
    const dup = (k: number) => Buffer.from([0x83, 0xa1, 0x61, k, 0xa1, 0x62, 0x02, 0xa1, 0x61, 0x03]);
    const many = Buffer.concat([Buffer.from([0xdc, 0x01, 0x00]), ...Array.from({ length: 256 }, (_, i) => dup(i & 0x7f))]);
    expectSameAsReference(many);
    const str8 = Buffer.concat([Buffer.from([0xdc, 0x00, 0x90]), ...Array.from({ length: 144 }, (_, i) => Buffer.from(i % 2 ? [0x81, 0xa1, 0x6b, 0x01] : [0x81, 0xd9, 0x01, 0x6b, 0x02]))]);
    expectSameAsReference(str8);
    // A one-byte key that is not UTF-8 where an ASCII key was expected.
    const notUtf8 = Buffer.concat([Buffer.from([0xdc, 0x00, 0x81]), ...Array.from({ length: 128 }, () => Buffer.from([0x81, 0xa1, 0x6b, 0x01])), Buffer.from([0x81, 0xa1, 0xe9, 0x01])]);
    expectSameAsReference(notUtf8);
  });

  it('a refused message leaves the decoder working for the next one', () => {
    expect(() => parseMessagePackMessage(b(0x96, 0x01, 0x80, 0xc1))).toThrow(ProtocolError);
    expect(parseMessagePackMessage(Buffer.from(encode([6])))).toEqual({ type: 6 });
  });
});

describe('MessagePack decoder: seeded comparison with the reference', () => {
  const ALPHABET = ['a', 'id', 'mode', 'ü', '✈', '🚁', '\u0000', 'x'.repeat(40), '__proto__', 'constructor', '1', '-0'];

  function randomValue(random: () => number, depth: number): unknown {
    const r = random();
    const pick = <T>(xs: readonly T[]): T => xs[Math.floor(random() * xs.length)];
    if (depth > 0 && r < 0.2) return Array.from({ length: Math.floor(random() * 5) }, () => randomValue(random, depth - 1));
    if (depth > 0 && r < 0.35) {
      const o: Record<string, unknown> = {};
      const n = Math.floor(random() * 5);
      for (let i = 0; i < n; i++) {
        const key = Array.from({ length: 1 + Math.floor(random() * 3) }, () => pick(ALPHABET)).join('');
        if (key !== '__proto__') o[key] = randomValue(random, depth - 1);
      }
      return o;
    }
    if (r < 0.45) return Array.from({ length: Math.floor(random() * 4) }, () => pick(ALPHABET)).join('');
    if (r < 0.55) return pick([0, 1, -1, 127, 128, -32, -33, 255, 256, 65535, 65536, -129, -32769, 2 ** 31, -(2 ** 31) - 1, 2 ** 32, 2 ** 40, -(2 ** 40), Number.MAX_SAFE_INTEGER]);
    if (r < 0.65) return (random() - 0.5) * 10 ** Math.floor(random() * 12);
    if (r < 0.7) return pick([null, true, false, Number.NaN, Infinity, -Infinity, -0]);
    if (r < 0.75) return Uint8Array.from({ length: Math.floor(random() * 6) }, () => Math.floor(random() * 256));
    if (r < 0.8) return pick([new Date(Math.floor(random() * 2 ** 41)), new Date(-Math.floor(random() * 2 ** 36)), new ExtData(Math.floor(random() * 128), Uint8Array.of(1, 2, 3))]);
    return `s${Math.floor(random() * 1000)}`;
  }

  it('random values (both float widths) decode to the reference value', () => {
    const random = rng(20261217);
    const encoders = [new Encoder(), new Encoder({ forceFloat32: true }), new Encoder({ forceIntegerToFloat: true })];
    for (let i = 0; i < 3_000; i++) {
      const value = randomValue(random, 1 + Math.floor(random() * 5));
      const bytes = encoders[i % encoders.length].encode(value);
      const got = expectSameAsReference(bytes);
      expect(got).toHaveProperty('value');
      expect(decodeMessagePack(Buffer.from(bytes), MAX_JSON_DEPTH)).not.toBe(NOT_TAKEN);
    }
  });

  it('corrupted bytes (flipped, cut, extended) give the reference value or the reference error', () => {
    const random = rng(7_031);
    let refused = 0;
    for (let i = 0; i < 6_000; i++) {
      const bytes = Buffer.from(encode(randomValue(random, 4)));
      const kind = random();
      let bad: Buffer;
      if (kind < 0.6) {
        bad = Buffer.from(bytes);
        const flips = 1 + Math.floor(random() * 3);
        for (let f = 0; f < flips && bad.length > 0; f++) bad[Math.floor(random() * bad.length)] = Math.floor(random() * 256);
      } else if (kind < 0.85) bad = bytes.subarray(0, Math.floor(random() * bytes.length));
      else bad = Buffer.concat([bytes, Buffer.from([Math.floor(random() * 256)])]);
      if ('error' in expectSameAsReference(bad)) refused++;
    }
    expect(refused).toBeGreaterThan(1_000);
  });
});
