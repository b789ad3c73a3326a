// Seeded fuzzing of what arrives after the handshake: valid messages mutated at random (bytes
// flipped, cut, spliced, fields swapped for values of other types), in both hub protocols. For every
// connection the hub must either go on serving it or close it with a Close message that says why,
// and never stop serving the others. A seed that fails is pinned below as a named regression.
import { isUtf8 } from 'node:buffer';
import { encode } from '@msgpack/msgpack';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { RawClient, type HubProtocolName } from './raw-client';
import { jsonRecord, lengthPrefixed, type WireMessage } from './wire';
import { expectStillServes, startDiagHub, type TestHub } from './hub';

const MAX_MESSAGE = 8192;

/** mulberry32: small, fast, good enough to pick mutations reproducibly. */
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

type Rand = () => number;
const pick = <T,>(r: Rand, xs: readonly T[]): T => xs[Math.floor(r() * xs.length)];

const ODD_VALUES: unknown[] = [null, true, 0, -1, 1.5, 2 ** 53, '', 'x', [], {}, [1, [2, [3]]], { type: 1 }, 'Echo'];

/** Valid client messages, as objects with the JSON protocol's field names. */
function validMessage(r: Rand, id: string): Record<string, unknown> {
  switch (Math.floor(r() * 6)) {
    case 0:
      return { type: 1, invocationId: id, target: 'Echo', arguments: [pick(r, ODD_VALUES)] };
    case 1:
      return { type: 4, invocationId: id, target: 'Counter', arguments: [3, 1] };
    case 2:
      return { type: 5, invocationId: id };
    case 3:
      return { type: 6 };
    case 4:
      return { type: 3, invocationId: id, result: pick(r, ODD_VALUES) };
    default:
      return { type: 2, invocationId: id, item: pick(r, ODD_VALUES) };
  }
}

function mutateObject(r: Rand, o: Record<string, unknown>): Record<string, unknown> {
  const copy: Record<string, unknown> = { ...o };
  const keys = [...Object.keys(copy), 'type', 'target', 'arguments', 'invocationId', 'streamIds', 'headers'];
  for (let i = 0, n = 1 + Math.floor(r() * 3); i < n; i++) {
    const key = pick(r, keys);
    if (r() < 0.2) delete copy[key];
    else copy[key] = key === 'type' && r() < 0.5 ? Math.floor(r() * 12) - 1 : pick(r, ODD_VALUES);
  }
  return copy;
}

function mutateBytes(r: Rand, bytes: Buffer): Buffer {
  const out = Buffer.from(bytes);
  switch (Math.floor(r() * 4)) {
    case 0: // flip a few bytes
      for (let i = 0, n = 1 + Math.floor(r() * 4); i < n && out.length > 0; i++) out[Math.floor(r() * out.length)] = Math.floor(r() * 256);
      return out;
    case 1: // cut
      return out.subarray(0, Math.floor(r() * out.length));
    case 2: // splice random bytes in
      return Buffer.concat([out.subarray(0, Math.floor(r() * out.length)), Buffer.from(Array.from({ length: 1 + Math.floor(r() * 8) }, () => Math.floor(r() * 256))), out.subarray(Math.floor(r() * out.length))]);
    default: // duplicate
      return Buffer.concat([out, out]);
  }
}

function messagepackOf(o: Record<string, unknown>): unknown[] {
  const t = o.type;
  switch (t) {
    case 1:
      return [1, {}, o.invocationId ?? null, o.target, o.arguments, []];
    case 2:
      return [2, {}, o.invocationId, o.item];
    case 3:
      return [3, {}, o.invocationId, 3, o.result];
    case 4:
      return [4, {}, o.invocationId, o.target, o.arguments, []];
    case 5:
      return [5, {}, o.invocationId];
    default:
      return [t, ...Object.values(o).slice(1)];
  }
}

/** How far a connection's frames stray from valid: odd values only, broken fields, broken bytes. */
type Mode = 'valid' | 'fields' | 'bytes';

function fuzzFrame(r: Rand, protocol: HubProtocolName, id: string, mode: Mode): { frame: Buffer; object: Record<string, unknown> } {
  const base = validMessage(r, id);
  const object = mode !== 'valid' && r() < 0.5 ? mutateObject(r, base) : base;
  const bytes =
    protocol === 'json' ? Buffer.from(jsonRecord(object)) : lengthPrefixed(encode(messagepackOf(object), { ignoreUndefined: true }));
  return { frame: mode === 'bytes' && r() < 0.5 ? mutateBytes(r, bytes) : bytes, object };
}

/** The first of two outcomes to happen; the other one's later failure is expected and dropped. */
async function firstOf<A, B>(a: Promise<A>, b: Promise<B>): Promise<A | B> {
  const settled = (p: Promise<A | B>) => p.then((value) => ({ ok: true as const, value }), (error: unknown) => ({ ok: false as const, error }));
  const first = await Promise.race([settled(a), settled(b)]);
  if (first.ok) return first.value;
  // the first to settle failed: the other may still succeed
  const both = await Promise.all([settled(a), settled(b)]);
  const success = both.find((x) => x.ok);
  if (success && success.ok) return success.value;
  throw first.error;
}

let hub: TestHub;
let witness: RawClient;

beforeAll(async () => {
  hub = await startDiagHub({ maximumReceiveMessageSize: MAX_MESSAGE, maximumParallelInvocationsPerClient: 4 });
  witness = await RawClient.connect(hub.url);
});

afterAll(async () => {
  await witness?.close();
  await hub?.close();
});

/**
 * Sends up to `frames` fuzzed frames on one connection, then checks the outcome: still serving
 * (an Echo completes), or closed with a Close message carrying an error.
 */
async function fuzzConnection(seed: number, protocol: HubProtocolName, mode: Mode, frames: number): Promise<'serving' | 'closed' | 'closedBySocket'> {
  const r = rng(seed);
  const c = await RawClient.connect(hub.url, protocol);
  // Closes that need no Close message from the hub: the client asked for it (a type 7 of its own), or
  // a text frame that is not UTF-8 (the WebSocket layer closes with 1007).
  let clientClose = false;
  let badText = false;
  for (let i = 0; i < frames && c.isOpen; i++) {
    const { frame, object } = fuzzFrame(r, protocol, `f${i}`, mode);
    const binary = protocol === 'messagepack' || r() < 0.3;
    if (object.type === 7) clientClose = true;
    if (!binary && !isUtf8(frame)) badText = true;
    c.send(frame, binary);
  }
  let close: WireMessage | undefined;
  if (c.isOpen) {
    // anything still in flight is answered before this Echo (one frame stream, handled in order)
    const outcome = await firstOf(
      c.invoke('Echo', ['after fuzz'], 8_000).then((m) => ({ kind: 'echo' as const, m })),
      c.next((m) => m.type === 7, 8_000, 'a Close').then((m) => ({ kind: 'close' as const, m })),
    ).catch((e: Error) => {
      // neither came: acceptable only if the socket closed (checked below), not on a timeout
      if (c.isOpen) throw e;
      return { kind: 'gone' as const, m: undefined };
    });
    if (outcome.kind === 'echo') {
      expect(outcome.m.result, `seed ${seed}: the Echo after the fuzz`).toBe('after fuzz');
      await c.close();
      return 'serving';
    }
    close = outcome.m;
  }
  close ??= c.received.find((m) => m.type === 7);
  if (!close) {
    const socket = await c.socketClosed(8_000);
    expect(clientClose || badText, `seed ${seed}: closed (${socket.code}) without a Close message`).toBe(true);
    expect(socket.code, `seed ${seed}`).not.toBe(1006);
    if (badText && !clientClose) expect(socket.code).toBe(1007);
    return 'closedBySocket';
  }
  expect(typeof close.error, `seed ${seed}: the Close error (${JSON.stringify(close.raw)})`).toBe('string');
  expect(String(close.error).length).toBeGreaterThan(0);
  const socket = await c.socketClosed(8_000);
  expect(socket.code, `seed ${seed}: a close frame, not a dropped socket`).not.toBe(1006);
  return 'closed';
}

describe('seeded fuzzing after the handshake', () => {
  for (const protocol of ['json', 'messagepack'] as const) {
    it(`${protocol}: valid messages with odd values never cost the connection (20 seeds x 8 frames)`, async () => {
      for (let seed = 1; seed <= 20; seed++) {
        expect(await fuzzConnection(seed * 7919, protocol, 'valid', 8), `seed ${seed * 7919}`).toBe('serving');
      }
      await expectStillServes(witness);
    });

    it(`${protocol}: broken fields and broken bytes are served or closed with a reason (2 x 30 seeds x 8 frames)`, async () => {
      const outcomes = { serving: 0, closed: 0, closedBySocket: 0 };
      for (let seed = 1; seed <= 30; seed++) {
        outcomes[await fuzzConnection(seed * 104729, protocol, 'fields', 8)]++;
        outcomes[await fuzzConnection(seed * 1299709, protocol, 'bytes', 8)]++;
      }
      // the mutations reach past the framing into the message checks: most end in a Close with a reason
      expect(outcomes.closed).toBeGreaterThan(outcomes.closedBySocket);
      await expectStillServes(witness);
    });
  }
});

describe('hostile shapes', () => {
  it('deeply nested arguments (JSON) get an answer, not a crash', async () => {
    const c = await RawClient.connect(hub.url);
    const depth = 3_000;
    c.send(`{"type":1,"invocationId":"deep","target":"Echo","arguments":[${'['.repeat(depth)}${']'.repeat(depth)}]}\x1e`);
    const answer = await firstOf(
      c.next((m) => m.type === 3 && m.invocationId === 'deep', 8_000, 'the deep Echo completion'),
      c.next((m) => m.type === 7, 8_000, 'a Close'),
    );
    expect(answer.type === 3 || typeof answer.error === 'string').toBe(true);
    await c.close();
    await expectStillServes(witness);
  });

  it('deeply nested arguments (MessagePack) get an answer, not a crash', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    const depth = 3_000;
    // fixarray of one element, nested, around a nil: built by hand so the encoder's own depth limit is not in the way
    const nested = Buffer.concat([Buffer.alloc(depth, 0x91), Buffer.from([0xc0])]);
    const head = Buffer.from(encode([1, {}, 'deep', 'Echo'])); // 0x94 ... : a 4-array; patch to a 6-array below
    head[0] = 0x96;
    const payload = Buffer.concat([head, Buffer.from([0x91]), nested, Buffer.from([0x90])]);
    c.send(lengthPrefixed(payload), true);
    const answer = await firstOf(
      c.next((m) => m.type === 3 && m.invocationId === 'deep', 8_000, 'the deep Echo completion'),
      c.next((m) => m.type === 7, 8_000, 'a Close'),
    );
    expect(answer.type === 3 || typeof answer.error === 'string').toBe(true);
    await c.close();
    await expectStillServes(witness);
  });

  it('a string argument of unpaired surrogates and NULs round-trips or is refused cleanly', async () => {
    const c = await RawClient.connect(hub.url);
    c.send('{"type":1,"invocationId":"s","target":"Echo","arguments":["\\ud800\\u0000\\udfff"]}\x1e');
    const done = await c.next((m) => m.type === 3 && m.invocationId === 's');
    expect(done.error ?? done.result).toBeDefined();
    await c.close();
    await expectStillServes(witness);
  });

  it('hundreds of tiny records in one frame are all handled', async () => {
    const c = await RawClient.connect(hub.url);
    const n = 300; // each record is ~60 bytes: one frame of ~18 KB, over the 8 KB message limit only as a whole
    c.send(Array.from({ length: n }, (_, i) => `{"type":1,"invocationId":"t${i}","target":"Echo","arguments":[${i}]}\x1e`).join(''));
    await c.next((m) => m.type === 3 && m.invocationId === `t${n - 1}`, 8_000);
    const results = c.received.filter((m) => m.type === 3).map((m) => m.result as number);
    expect(results.sort((x, y) => x - y)).toEqual(Array.from({ length: n - 1 }, (_, i) => i));
    await c.close();
  });
});
