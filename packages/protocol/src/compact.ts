import { z } from 'zod';
import { FlightMode } from './primitives';

// Compact state frames: states as columns of typed arrays in one binary blob, for subscribers that
// ask for `encoding: 'compact'`. A frame is built on the hub once per publisher batch for whole-world
// subscribers, and per region subscriber from the hub's columns of newest states (StateColumns), and
// decoded by a subscriber into typed arrays it reuses, without one object per state. Agents are named
// by numeric handles that the hub gives in announcements and snapshots.
//
// Layout (little-endian; every offset is from the start of the frame):
//   header, 24 bytes: u8 version (1) | u8 flags (0) | u16 header bytes (24) | u32 states (all blocks)
//                     | u32 handleSpace | u32 blocks | f64 hubTime (ms, when the hub built the frame)
//   then `blocks` blocks, each starting at a multiple of 8:
//     u32 n | u32 0 | f64 t[n] | f32 position[3n] | f32 velocity[3n] | f32 attitude[3n]
//     | u32 handle[n] | u32 seq[n] | u32 epoch[n] (0xFFFFFFFF: none) | u8 mode[n] | zero padding to 8
// Vectors are interleaved [x0, y0, z0, x1, ...]; `mode` indexes FLIGHT_MODES; `seq` is the state's
// seq modulo 2^32. Positions are float32 ENU metres: at 20 km from the world origin a float32 step is
// 1/512 m, so a position keeps 1 mm (0.98 mm worst case); at 100 km 4 mm, at the 1,000 km limit 3.2 cm.

export const FRAME_VERSION = 1;
export const FRAME_HEADER_BYTES = 24;
const BLOCK_HEADER_BYTES = 8;
/** Bytes per state in a block (before the block's padding). */
export const FRAME_BYTES_PER_STATE = 8 + 3 * 12 + 3 * 4 + 1;
/** `epoch` of a state that carried none. */
export const NO_EPOCH = 0xffffffff;
/** Flight modes in the order of their index in a frame's `mode` column. */
export const FLIGHT_MODES: readonly FlightMode[] = FlightMode.options;
const MODE_INDEX = new Map<string, number>(FLIGHT_MODES.map((m, i) => [m, i]));

/** The frame's bytes: a MessagePack bin, or base64 text in JSON. */
export const FrameBytes = z
  .union([z.base64(), z.instanceof(Uint8Array)])
  .meta({ id: 'FrameBytes', description: 'a compact state frame (layout in docs/protocol.md): base64 text in JSON, bin in MessagePack' });

export const AgentStateFrame = z
  .object({ frame: FrameBytes })
  .meta({ id: 'AgentStateFrame', description: 'states in the compact binary layout, for subscriptions with encoding "compact"' });
export type AgentStateFrame = z.infer<typeof AgentStateFrame>;

/** What an encoder needs of a state (an AgentState fits). */
export interface FrameState {
  readonly id: string;
  readonly seq: number;
  readonly t: number;
  readonly position: readonly number[];
  readonly velocity: readonly number[];
  readonly attitude: readonly number[];
  readonly mode: string;
  readonly epoch?: number | undefined;
}

const hasBuffer = typeof (globalThis as { Buffer?: unknown }).Buffer === 'function';
const B64 = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/';

function toBase64(bytes: Uint8Array): string {
  if (hasBuffer) return Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength).toString('base64');
  let out = '';
  let i = 0;
  for (; i + 2 < bytes.length; i += 3) {
    const n = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    out += B64[n >> 18] + B64[(n >> 12) & 63] + B64[(n >> 6) & 63] + B64[n & 63];
  }
  if (i < bytes.length) {
    const n = (bytes[i] << 16) | ((bytes[i + 1] ?? 0) << 8);
    out += B64[n >> 18] + B64[(n >> 12) & 63] + (i + 1 < bytes.length ? B64[(n >> 6) & 63] : '=') + '=';
  }
  return out;
}

const B64_INDEX = new Int16Array(128).fill(-1);
for (let i = 0; i < B64.length; i++) B64_INDEX[B64.charCodeAt(i)] = i;

/** Decodes base64 into `out` (grown when short); returns the bytes written. */
function fromBase64(text: string, out: { bytes: Uint8Array }): number {
  let end = text.length;
  while (end > 0 && text.charCodeAt(end - 1) === 61) end--;
  const size = Math.floor((end * 3) / 4);
  if (out.bytes.length < size) out.bytes = new Uint8Array(alignedCapacity(size));
  const dst = out.bytes;
  let bits = 0;
  let acc = 0;
  let o = 0;
  for (let i = 0; i < end; i++) {
    const c = text.charCodeAt(i);
    const v = c < 128 ? B64_INDEX[c] : -1;
    if (v < 0) throw new Error(`AgentStateFrame: frame: not base64 (character ${i})`);
    acc = (acc << 6) | v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      dst[o++] = (acc >> bits) & 0xff;
    }
  }
  return o;
}

function alignedCapacity(n: number): number {
  return Math.max(1024, 2 ** Math.ceil(Math.log2(n)));
}

/** A frame's bytes: a Uint8Array that JSON writes as base64 text (MessagePack writes it as bin). */
export class FrameBuffer extends Uint8Array {
  toJSON(): string {
    return toBase64(this);
  }
}

const pad8 = (n: number) => (n + 7) & ~7;

/** Size of one block of `n` states, padding included. */
export function blockBytes(n: number): number {
  return pad8(BLOCK_HEADER_BYTES + FRAME_BYTES_PER_STATE * n);
}

/** Writes the header of a block of `n` states at `offset` of `buffer` (a multiple of 8) and returns views of its columns, in the layout's order. */
function blockViews(buffer: ArrayBuffer, offset: number, n: number) {
  new Uint32Array(buffer, offset, 2)[0] = n;
  let at = offset + BLOCK_HEADER_BYTES;
  const t = new Float64Array(buffer, at, n);
  at += 8 * n;
  const p = new Float32Array(buffer, at, 3 * n);
  at += 12 * n;
  const v = new Float32Array(buffer, at, 3 * n);
  at += 12 * n;
  const a = new Float32Array(buffer, at, 3 * n);
  at += 12 * n;
  const h = new Uint32Array(buffer, at, n);
  at += 4 * n;
  const seq = new Uint32Array(buffer, at, n);
  at += 4 * n;
  const epoch = new Uint32Array(buffer, at, n);
  at += 4 * n;
  const mode = new Uint8Array(buffer, at, n);
  return { t, p, v, a, h, seq, epoch, mode };
}

/** Writes one block of `states` at `offset` of `buffer` (a multiple of 8); `handleAt(i)` names state i. */
function writeBlock(buffer: ArrayBuffer, offset: number, states: readonly FrameState[], handleAt: (i: number) => number): void {
  const n = states.length;
  const { t, p, v, a, h, seq, epoch, mode } = blockViews(buffer, offset, n);
  for (let i = 0; i < n; i++) {
    const s = states[i];
    const k = 3 * i;
    t[i] = s.t;
    const sp = s.position, sv = s.velocity, sa = s.attitude;
    p[k] = sp[0];
    p[k + 1] = sp[1];
    p[k + 2] = sp[2];
    v[k] = sv[0];
    v[k + 1] = sv[1];
    v[k + 2] = sv[2];
    a[k] = sa[0];
    a[k + 1] = sa[1];
    a[k + 2] = sa[2];
    h[i] = handleAt(i);
    seq[i] = s.seq >>> 0;
    epoch[i] = s.epoch === undefined ? NO_EPOCH : s.epoch >>> 0;
    mode[i] = MODE_INDEX.get(s.mode) ?? 0;
  }
}

/**
 * Encodes states as one block. `handleOf` names each agent. The block is its own aligned buffer, so
 * frames are assembled from blocks by copying (`assembleFrame`).
 */
export function encodeBlock(states: readonly FrameState[], handleOf: (id: string) => number): Uint8Array {
  const buffer = new ArrayBuffer(blockBytes(states.length));
  writeBlock(buffer, 0, states, (i) => handleOf(states[i].id));
  return new Uint8Array(buffer);
}

function writeHeader(out: Uint8Array, count: number, handleSpace: number, blocks: number, hubTime: number): void {
  const view = new DataView(out.buffer, out.byteOffset, FRAME_HEADER_BYTES);
  view.setUint8(0, FRAME_VERSION);
  view.setUint8(1, 0);
  view.setUint16(2, FRAME_HEADER_BYTES, true);
  view.setUint32(4, count, true);
  view.setUint32(8, handleSpace >>> 0, true);
  view.setUint32(12, blocks, true);
  view.setFloat64(16, hubTime, true);
}

/** A frame of blocks (each from encodeBlock), with the hub's handle space and time. */
export function assembleFrame(blocks: readonly Uint8Array[], handleSpace: number, hubTime: number): FrameBuffer {
  let size = FRAME_HEADER_BYTES;
  let count = 0;
  for (const b of blocks) {
    size += b.byteLength;
    count += new Uint32Array(b.buffer, b.byteOffset, 1)[0];
  }
  const out = new FrameBuffer(size);
  writeHeader(out, count, handleSpace, blocks.length, hubTime);
  let at = FRAME_HEADER_BYTES;
  for (const b of blocks) {
    out.set(b, at);
    at += b.byteLength;
  }
  return out;
}

/** Encodes states as a frame of one block, written in place (no block copied). */
export function encodeStateFrame(states: readonly FrameState[], handleOf: (id: string) => number, handleSpace: number, hubTime: number): FrameBuffer {
  const out = new FrameBuffer(FRAME_HEADER_BYTES + blockBytes(states.length));
  writeHeader(out, states.length, handleSpace, 1, hubTime);
  writeBlock(out.buffer as ArrayBuffer, FRAME_HEADER_BYTES, states, (i) => handleOf(states[i].id));
  return out;
}

/** Encodes states as a frame of one block where the caller has each state's handle already (`handles[i]`). */
export function encodeStateFrameWithHandles(states: readonly FrameState[], handles: ArrayLike<number>, handleSpace: number, hubTime: number): FrameBuffer {
  if (handles.length !== states.length) throw new RangeError(`encodeStateFrameWithHandles: ${handles.length} handles for ${states.length} states`);
  const out = new FrameBuffer(FRAME_HEADER_BYTES + blockBytes(states.length));
  writeHeader(out, states.length, handleSpace, 1, hubTime);
  writeBlock(out.buffer as ArrayBuffer, FRAME_HEADER_BYTES, states, (i) => handles[i]);
  return out;
}

/**
 * The fields a frame carries, in its column types, by handle (entry h is agent h's): the hub keeps the
 * newest state of each agent here as it arrives and gathers frames from it by handle list
 * (`encodeStateFrameFromColumns`), so a state read from its object once is encoded for any number of
 * subscribers by copying numbers. Grown by doubling; vectors are interleaved, 3 entries per handle.
 */
export class StateColumns {
  /** Handles 0..capacity-1 fit. */
  capacity = 0;
  t = new Float64Array(0);
  position = new Float32Array(0);
  velocity = new Float32Array(0);
  attitude = new Float32Array(0);
  seq = new Uint32Array(0);
  epoch = new Uint32Array(0);
  mode = new Uint8Array(0);

  constructor(capacity = 1024) {
    this.resize(Math.max(1, capacity));
  }

  /** Makes room for `handle` (the arrays are replaced: read them after this, not before). */
  reserve(handle: number): void {
    if (handle < this.capacity) return;
    let cap = this.capacity;
    while (cap <= handle) cap *= 2;
    this.resize(cap);
  }

  /** Writes state `s` as entry `handle` (which must fit: `reserve` first), as a frame encodes it. */
  write(handle: number, s: FrameState): void {
    const k = 3 * handle;
    this.t[handle] = s.t;
    const sp = s.position, sv = s.velocity, sa = s.attitude;
    const p = this.position, v = this.velocity, a = this.attitude;
    p[k] = sp[0];
    p[k + 1] = sp[1];
    p[k + 2] = sp[2];
    v[k] = sv[0];
    v[k + 1] = sv[1];
    v[k + 2] = sv[2];
    a[k] = sa[0];
    a[k + 1] = sa[1];
    a[k + 2] = sa[2];
    this.seq[handle] = s.seq >>> 0;
    this.epoch[handle] = s.epoch === undefined ? NO_EPOCH : s.epoch >>> 0;
    this.mode[handle] = MODE_INDEX.get(s.mode) ?? 0;
  }

  private resize(cap: number): void {
    const grow = <T extends Float64Array | Float32Array | Uint32Array | Uint8Array>(old: T, make: (n: number) => T, n: number): T => {
      const next = make(n);
      next.set(old);
      return next;
    };
    this.t = grow(this.t, (n) => new Float64Array(n), cap);
    this.position = grow(this.position, (n) => new Float32Array(n), 3 * cap);
    this.velocity = grow(this.velocity, (n) => new Float32Array(n), 3 * cap);
    this.attitude = grow(this.attitude, (n) => new Float32Array(n), 3 * cap);
    this.seq = grow(this.seq, (n) => new Uint32Array(n), cap);
    this.epoch = grow(this.epoch, (n) => new Uint32Array(n), cap);
    this.mode = grow(this.mode, (n) => new Uint8Array(n), cap);
    this.capacity = cap;
  }
}

/**
 * Encodes, as a frame of one block, the states of `columns` at `handles[0..count-1]` (in that order):
 * the same bytes as `encodeStateFrameWithHandles` writes for the states the columns were written from.
 */
export function encodeStateFrameFromColumns(columns: StateColumns, handles: Uint32Array, count: number, handleSpace: number, hubTime: number): FrameBuffer {
  if (count > handles.length) throw new RangeError(`encodeStateFrameFromColumns: count ${count} is more than the ${handles.length} handles given`);
  const out = new FrameBuffer(FRAME_HEADER_BYTES + blockBytes(count));
  writeHeader(out, count, handleSpace, 1, hubTime);
  gatherBlock(out.buffer as ArrayBuffer, FRAME_HEADER_BYTES, columns, handles, count);
  return out;
}

// The gathering loop is a function of its own, apart from the FrameBuffer construction: V8 gave up
// optimizing a function that both constructs the Uint8Array subclass and loops (its compilation was
// aborted again and again on a dependency change), and the loop then ran ten times slower.
/** Writes one block of the states of `columns` at `handles[0..n-1]` at `offset` of `buffer` (a multiple of 8). */
function gatherBlock(buffer: ArrayBuffer, offset: number, columns: StateColumns, handles: Uint32Array, n: number): void {
  const { t, p, v, a, h, seq, epoch, mode } = blockViews(buffer, offset, n);
  const T = columns.t, P = columns.position, V = columns.velocity, A = columns.attitude;
  const S = columns.seq, E = columns.epoch, M = columns.mode;
  const cap = columns.capacity;
  for (let i = 0; i < n; i++) {
    const handle = handles[i];
    if (handle >= cap) throw new RangeError(`encodeStateFrameFromColumns: handle ${handle} is past the columns' capacity ${cap}`);
    const j = 3 * handle;
    const k = 3 * i;
    t[i] = T[handle];
    p[k] = P[j];
    p[k + 1] = P[j + 1];
    p[k + 2] = P[j + 2];
    v[k] = V[j];
    v[k + 1] = V[j + 1];
    v[k + 2] = V[j + 2];
    a[k] = A[j];
    a[k + 1] = A[j + 1];
    a[k + 2] = A[j + 2];
    h[i] = handle;
    seq[i] = S[handle];
    epoch[i] = E[handle];
    mode[i] = M[handle];
  }
}

/**
 * Decodes frames into columns it owns and reuses: after `decode`, entries 0..count-1 of the arrays
 * hold the frame's states (vectors interleaved, 3 per state). The arrays are valid until the next
 * decode; nothing is allocated per state (nor per frame, once the arrays are big enough).
 */
export class StateFrameDecoder {
  count = 0;
  handleSpace = 0;
  hubTime = 0;
  handle = new Uint32Array(0);
  seq = new Uint32Array(0);
  epoch = new Uint32Array(0);
  mode = new Uint8Array(0);
  t = new Float64Array(0);
  position = new Float32Array(0);
  velocity = new Float32Array(0);
  attitude = new Float32Array(0);
  // An 8-aligned copy of the frame, so typed views can read its columns.
  private scratch = { bytes: new Uint8Array(1024) };
  private f64 = new Float64Array(this.scratch.bytes.buffer);
  private f32 = new Float32Array(this.scratch.bytes.buffer);
  private u32 = new Uint32Array(this.scratch.bytes.buffer);

  /** Decodes a frame (bin bytes, or base64 text from a JSON connection); returns the state count. */
  decode(frame: Uint8Array | string): number {
    let size: number;
    if (typeof frame === 'string') {
      size = fromBase64(frame, this.scratch);
    } else {
      size = frame.byteLength;
      if (this.scratch.bytes.length < size) this.scratch.bytes = new Uint8Array(alignedCapacity(size));
      this.scratch.bytes.set(frame);
    }
    const bytes = this.scratch.bytes;
    if (this.f64.buffer !== bytes.buffer) {
      this.f64 = new Float64Array(bytes.buffer);
      this.f32 = new Float32Array(bytes.buffer);
      this.u32 = new Uint32Array(bytes.buffer);
    }
    if (size < FRAME_HEADER_BYTES) throw new Error(`AgentStateFrame: frame: ${size} bytes, shorter than the ${FRAME_HEADER_BYTES}-byte header`);
    if (bytes[0] !== FRAME_VERSION) throw new Error(`AgentStateFrame: frame: layout version ${bytes[0]}, this decoder reads version ${FRAME_VERSION}`);
    const u32 = this.u32;
    const count = u32[1];
    const blocks = u32[3];
    this.handleSpace = u32[2];
    this.hubTime = this.f64[2];
    this.reserve(count);
    let at = FRAME_HEADER_BYTES;
    let o = 0;
    for (let b = 0; b < blocks; b++) {
      if (at + BLOCK_HEADER_BYTES > size) throw new Error(`AgentStateFrame: frame: block ${b} starts past the end (${size} bytes)`);
      const n = u32[at >> 2];
      if (at + blockBytes(n) > size || o + n > count) throw new Error(`AgentStateFrame: frame: block ${b} of ${n} states overruns the frame (${size} bytes, ${count} states)`);
      let c = at + BLOCK_HEADER_BYTES;
      copy(this.f64, c >> 3, this.t, o, n);
      c += 8 * n;
      copy(this.f32, c >> 2, this.position, 3 * o, 3 * n);
      c += 12 * n;
      copy(this.f32, c >> 2, this.velocity, 3 * o, 3 * n);
      c += 12 * n;
      copy(this.f32, c >> 2, this.attitude, 3 * o, 3 * n);
      c += 12 * n;
      copy(u32, c >> 2, this.handle, o, n);
      c += 4 * n;
      copy(u32, c >> 2, this.seq, o, n);
      c += 4 * n;
      copy(u32, c >> 2, this.epoch, o, n);
      c += 4 * n;
      copy(bytes, c, this.mode, o, n);
      o += n;
      at += blockBytes(n);
    }
    if (o !== count) throw new Error(`AgentStateFrame: frame: header says ${count} states, blocks hold ${o}`);
    this.count = count;
    return count;
  }

  /** The flight mode of state i. */
  modeOf(i: number): FlightMode {
    return FLIGHT_MODES[this.mode[i]] ?? 'hold';
  }

  private reserve(n: number): void {
    if (this.handle.length >= n) return;
    const cap = Math.max(64, 2 ** Math.ceil(Math.log2(n)));
    this.handle = new Uint32Array(cap);
    this.seq = new Uint32Array(cap);
    this.epoch = new Uint32Array(cap);
    this.mode = new Uint8Array(cap);
    this.t = new Float64Array(cap);
    this.position = new Float32Array(3 * cap);
    this.velocity = new Float32Array(3 * cap);
    this.attitude = new Float32Array(3 * cap);
  }
}

type Numbers = Float64Array | Float32Array | Uint32Array | Uint8Array;

function copy(from: Numbers, start: number, to: Numbers, at: number, n: number): void {
  for (let i = 0; i < n; i++) to[at + i] = from[start + i];
}
