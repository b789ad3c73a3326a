import { describe, expect, it } from 'vitest';
import { rng } from '@cam/testing';
import {
  FLIGHT_MODES,
  FrameBuffer,
  NO_EPOCH,
  StateColumns,
  StateFrameDecoder,
  assembleFrame,
  encodeBlock,
  encodeStateFrame,
  encodeStateFrameFromColumns,
  encodeStateFrameWithHandles,
  type AgentState,
} from '../src/index';

// Compact frames: what the hub encodes, a subscriber decodes to the same states (float32 where the
// layout says so), from bin bytes and from base64 text alike; malformed frames fail with a clear error.

function states(n: number, seed: number, spread = 20_000): AgentState[] {
  const r = rng(seed);
  return Array.from({ length: n }, (_, i) => ({
    id: `agent-${seed}-${i}`,
    seq: Math.floor(r() * 1e6),
    t: r() * 3600,
    position: [(r() * 2 - 1) * spread, (r() * 2 - 1) * spread, r() * 600],
    velocity: [(r() * 2 - 1) * 60, (r() * 2 - 1) * 60, (r() * 2 - 1) * 5],
    attitude: [(r() * 2 - 1) * 0.3, (r() * 2 - 1) * 0.3, (r() * 2 - 1) * Math.PI],
    mode: FLIGHT_MODES[i % FLIGHT_MODES.length],
    ...(i % 3 === 0 ? {} : { epoch: i }),
  }));
}

function handles(list: AgentState[]): (id: string) => number {
  const map = new Map(list.map((s, i) => [s.id, i + 1]));
  return (id) => map.get(id)!;
}

function expectDecoded(d: StateFrameDecoder, list: AgentState[], handleOf: (id: string) => number, offset = 0): void {
  for (let i = 0; i < list.length; i++) {
    const s = list[i];
    const j = offset + i;
    expect(d.handle[j]).toBe(handleOf(s.id));
    expect(d.seq[j]).toBe(s.seq);
    expect(d.t[j]).toBe(s.t);
    expect(d.modeOf(j)).toBe(s.mode);
    expect(d.epoch[j]).toBe(s.epoch ?? NO_EPOCH);
    for (let k = 0; k < 3; k++) {
      expect(d.position[3 * j + k]).toBe(Math.fround(s.position[k]));
      expect(d.velocity[3 * j + k]).toBe(Math.fround(s.velocity[k]));
      expect(d.attitude[3 * j + k]).toBe(Math.fround(s.attitude[k]));
    }
  }
}

describe('compact state frames', () => {
  it('writes the same bytes whether handles are looked up, given in an array, or the block is assembled', () => {
    const list = states(33, 2);
    const h = handles(list);
    const direct = encodeStateFrame(list, h, 9, 123.5);
    expect(Buffer.from(encodeStateFrameWithHandles(list, list.map((s) => h(s.id)), 9, 123.5))).toEqual(Buffer.from(direct));
    expect(Buffer.from(assembleFrame([encodeBlock(list, h)], 9, 123.5))).toEqual(Buffer.from(direct));
    expect(() => encodeStateFrameWithHandles(list, [1, 2], 9, 0)).toThrow('2 handles for 33 states');
  });

  it('writes the same bytes from columns by handle list as from the states, past the columns\' first capacity', () => {
    const list = states(300, 9).map((s, i) => (i % 7 === 0 ? { ...s, seq: 2 ** 40 + i, epoch: 2 ** 33 + i } : s));
    const h = handles(list);
    const columns = new StateColumns(2);
    // Written in another order than they are encoded, each handle once, the arrays growing on the way.
    for (let i = list.length - 1; i >= 0; i--) {
      columns.reserve(h(list[i].id));
      columns.write(h(list[i].id), list[i]);
    }
    expect(columns.capacity).toBeGreaterThan(300);
    // Any order, any subset: the frame holds those states in that order.
    const order = list.map((_, i) => i).filter((i) => i % 5 !== 3).sort((a, b) => ((a * 37) % 101) - ((b * 37) % 101));
    const picked = order.map((i) => list[i]);
    const ids = Uint32Array.from(picked.map((s) => h(s.id)));
    const expected = encodeStateFrameWithHandles(picked, ids, 0xfeedf00d, 42.25);
    // `count` may be less than the handles given (a reused scratch array).
    const scratch = new Uint32Array(ids.length + 10);
    scratch.set(ids);
    const fromColumns = encodeStateFrameFromColumns(columns, scratch, ids.length, 0xfeedf00d, 42.25);
    expect(fromColumns).toBeInstanceOf(FrameBuffer);
    expect(Buffer.from(fromColumns)).toEqual(Buffer.from(expected));
    expect(JSON.stringify({ frame: fromColumns })).toBe(JSON.stringify({ frame: expected }));
    // A newer state of one agent replaces its entry.
    const newer = { ...picked[0], seq: 5, position: [1, 2, 3] as [number, number, number], mode: 'land' as const, epoch: undefined };
    columns.write(ids[0], newer);
    expect(Buffer.from(encodeStateFrameFromColumns(columns, ids, 1, 1, 0))).toEqual(Buffer.from(encodeStateFrameWithHandles([newer], [ids[0]], 1, 0)));
    expect(encodeStateFrameFromColumns(columns, ids, 0, 1, 0).byteLength).toBe(24 + 8);
    expect(() => encodeStateFrameFromColumns(columns, ids, ids.length + 1, 1, 0)).toThrow(`count ${ids.length + 1} is more than the ${ids.length} handles given`);
    expect(() => encodeStateFrameFromColumns(columns, Uint32Array.of(columns.capacity), 1, 1, 0)).toThrow(`past the columns' capacity ${columns.capacity}`);
  });

  it('round-trips a batch through bin bytes and through base64 text', () => {
    const list = states(257, 1);
    const h = handles(list);
    const frame = encodeStateFrame(list, h, 0xdeadbeef, 1_797_163_260_123);
    expect(frame).toBeInstanceOf(FrameBuffer);
    const d = new StateFrameDecoder();
    expect(d.decode(frame)).toBe(257);
    expect(d.handleSpace).toBe(0xdeadbeef);
    expect(d.hubTime).toBe(1_797_163_260_123);
    expectDecoded(d, list, h);
    // JSON writes the frame as base64 text; the decoder reads that too.
    const text = JSON.parse(JSON.stringify({ frame })).frame as string;
    expect(typeof text).toBe('string');
    const e = new StateFrameDecoder();
    expect(e.decode(text)).toBe(257);
    expectDecoded(e, list, h);
  });

  it('reads a frame of several blocks at any byte offset (a MessagePack bin is rarely aligned)', () => {
    const a = states(5, 2);
    const b = states(11, 3);
    const all = [...a, ...b];
    const h = handles(all);
    const frame = assembleFrame([encodeBlock(a, h), encodeBlock(b, h)], 7, 0);
    const shifted = new Uint8Array(frame.byteLength + 3);
    shifted.set(frame, 3);
    const d = new StateFrameDecoder();
    expect(d.decode(shifted.subarray(3))).toBe(16);
    expectDecoded(d, a, h, 0);
    expectDecoded(d, b, h, 5);
  });

  it('keeps a position within 1 mm at 20 km from the origin', () => {
    const list = states(1_000, 4, 20_000).map((s) => ({ ...s, position: [20_000 - Math.random(), -19_999.123456, 450.0001] as [number, number, number] }));
    const d = new StateFrameDecoder();
    d.decode(encodeStateFrame(list, handles(list), 1, 0));
    let worst = 0;
    for (let i = 0; i < list.length; i++) for (let k = 0; k < 3; k++) worst = Math.max(worst, Math.abs(d.position[3 * i + k] - list[i].position[k]));
    expect(worst).toBeLessThanOrEqual(0.001);
  });

  it('reuses its arrays: a smaller frame after a larger one allocates nothing', () => {
    const d = new StateFrameDecoder();
    d.decode(encodeStateFrame(states(100, 5), handles(states(100, 5)), 1, 0));
    const position = d.position;
    const small = states(10, 6);
    expect(d.decode(encodeStateFrame(small, handles(small), 1, 0))).toBe(10);
    expect(d.position).toBe(position);
  });

  it('refuses malformed frames with the limit in the message', () => {
    const list = states(4, 7);
    const frame = encodeStateFrame(list, handles(list), 1, 0);
    const d = new StateFrameDecoder();
    expect(() => d.decode(frame.subarray(0, 10))).toThrow('shorter than the 24-byte header');
    expect(() => d.decode(frame.subarray(0, frame.byteLength - 8))).toThrow('overruns the frame');
    const other = frame.slice();
    other[0] = 9;
    expect(() => d.decode(other)).toThrow('layout version 9');
    expect(() => d.decode('not base64!')).toThrow('not base64');
  });
});
