// The fast MessagePack decoder of inbound messages. It gives exactly the values of the reference
// decoder (@msgpack/msgpack's Decoder with its default options: maps as plain objects with string or
// number keys, bin as a view of the message's bytes, 64-bit integers as numbers, ext types through
// the default extension codec, so timestamps are Dates and other types ExtData) and counts nesting
// while it decodes, so no second walk is needed for the depth limit.
//
// It takes only what it can decode exactly: whatever it does not take (malformed bytes, nesting past
// the limit, a `__proto__` key, a string that is not strictly valid UTF-8 or begins with a byte order
// mark, a key that is not a string or a number) makes `decodeMessagePack` return NOT_TAKEN, and the caller runs the reference decoder,
// which either states the problem in its own words or gives the value. So a refused message is
// refused with the same error as before, and the fast path never needs error texts of its own.
//
// Short ASCII strings (agent ids, modes, keys: the same few thousand every batch) come from caches
// keyed by their bytes, so a batch of states allocates no string it has seen before; maps of a
// layout that repeats are checked against it and built in one piece (see "Shapes" below).
import { ExtensionCodec } from '@msgpack/msgpack';

/** What decodeMessagePack returns for bytes it leaves to the reference decoder. */
export const NOT_TAKEN: unique symbol = Symbol('not taken');

/** Thrown inside the decoder only (allocated once, no stack); decodeMessagePack turns it into NOT_TAKEN. */
const NOT_TAKEN_SIGNAL: unknown = Object.freeze({ notTaken: true });

/** Strings up to this many bytes are looked up in a cache (longer ones are decoded each time). */
const CACHED_MAX_BYTES = 32;

/**
 * Short ASCII strings by their bytes: an open-addressing hash table (linear probing, '' = empty
 * slot), at most half full; when it would pass that, it starts over empty, so its memory is bounded
 * whatever strings arrive, and the strings that repeat are back after one batch.
 */
class StringCache {
  private readonly slots: string[];
  private readonly mask: number;
  private entries = 0;

  /** `intern`: the strings are map keys, made property names once (so each store needs no lookup). */
  constructor(
    size: number,
    private readonly intern: boolean,
  ) {
    this.slots = new Array<string>(size).fill('');
    this.mask = size - 1;
  }

  /** The string of bytes[start, start + n) (1 <= n <= CACHED_MAX_BYTES), or undefined when they are not all ASCII. */
  get(bytes: Buffer, start: number, n: number): string | undefined {
    // FNV-1a over the bytes, then a final mix so that the low bits depend on all of them.
    let h = 0x811c9dc5;
    for (let i = start; i < start + n; i++) {
      const b = bytes[i];
      if (b >= 0x80) return undefined;
      h = Math.imul(h ^ b, 0x01000193);
    }
    h ^= h >>> 16;
    h = Math.imul(h, 0x85ebca6b);
    h ^= h >>> 13;
    const slots = this.slots;
    const mask = this.mask;
    let slot = h & mask;
    for (let known = slots[slot]; known.length !== 0; known = slots[slot]) {
      if (known.length === n) {
        let i = 0;
        while (i < n && known.charCodeAt(i) === bytes[start + i]) i++;
        if (i === n) return known;
      }
      slot = (slot + 1) & mask;
    }
    let s = bytes.toString('latin1', start, start + n);
    if (this.intern) s = Object.keys({ [s]: 0 })[0];
    if (this.entries === slots.length >> 1) {
      slots.fill('');
      this.entries = 0;
      slot = h & mask;
      while (slots[slot].length !== 0) slot = (slot + 1) & mask;
    }
    slots[slot] = s;
    this.entries++;
    return s;
  }
}

/** Map keys: a few dozen names. Values: agent ids, modes and the like, a few thousand. */
const keys = new StringCache(1 << 12, true);
const values = new StringCache(1 << 15, false);

const utf8 = new TextDecoder('utf-8', { fatal: true, ignoreBOM: true });
const EMPTY = Buffer.alloc(0);

// The message being decoded (one at a time: nothing here re-enters the decoder).
let bytes: Buffer = EMPTY;
const EMPTY_VIEW: DataView = new DataView(new ArrayBuffer(0));
let view = EMPTY_VIEW;
let pos = 0;
let end = 0;

/**
 * The value of one MessagePack message (`message` holds exactly it), or NOT_TAKEN when the bytes are
 * not one valid value, nest arrays, maps and ext values deeper than `maxDepth`, or hold anything this
 * decoder leaves to the reference decoder (see the header).
 */
export function decodeMessagePack(message: Uint8Array, maxDepth: number): unknown {
  bytes = Buffer.isBuffer(message) ? message : Buffer.from(message.buffer, message.byteOffset, message.byteLength);
  view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  pos = 0;
  end = bytes.length;
  top = 0;
  try {
    const value = read(maxDepth);
    return pos === end ? value : NOT_TAKEN;
  } catch {
    // NOT_TAKEN_SIGNAL, a RangeError of a DataView read past the end, or an error of the extension
    // codec (a timestamp of a wrong size): the reference decoder says what is wrong.
    return NOT_TAKEN;
  } finally {
    bytes = EMPTY; // hold no message after its decoding, nor any of its values
    view = EMPTY_VIEW;
    valueStack.fill(undefined, 0, topMax);
    topMax = 0;
  }
}

/** One value; `depth` is how many more levels of arrays, maps and ext values may open here. */
function read(depth: number): unknown {
  if (pos >= end) throw NOT_TAKEN_SIGNAL;
  const head = bytes[pos++];
  if (head < 0x80) return head;
  if (head >= 0xe0) return head - 0x100;
  if (head < 0x90) return readMap(head - 0x80, depth);
  if (head < 0xa0) return readArray(head - 0x90, depth);
  if (head < 0xc0) return readString(head - 0xa0);
  switch (head) {
    case 0xc0:
      return null;
    case 0xc2:
      return false;
    case 0xc3:
      return true;
    case 0xc4:
      return readBin(u8());
    case 0xc5:
      return readBin(u16());
    case 0xc6:
      return readBin(u32());
    case 0xc7:
      return readExt(u8(), depth);
    case 0xc8:
      return readExt(u16(), depth);
    case 0xc9:
      return readExt(u32(), depth);
    case 0xca: {
      const v = view.getFloat32(pos);
      pos += 4;
      return v;
    }
    case 0xcb: {
      const v = view.getFloat64(pos);
      pos += 8;
      return v;
    }
    case 0xcc:
      return u8();
    case 0xcd:
      return u16();
    case 0xce:
      return u32();
    case 0xcf: {
      // Numbers, as the reference decoder gives them (beyond 2^53 they round).
      const v = view.getUint32(pos) * 0x1_0000_0000 + view.getUint32(pos + 4);
      pos += 8;
      return v;
    }
    case 0xd0: {
      const v = view.getInt8(pos);
      pos += 1;
      return v;
    }
    case 0xd1: {
      const v = view.getInt16(pos);
      pos += 2;
      return v;
    }
    case 0xd2: {
      const v = view.getInt32(pos);
      pos += 4;
      return v;
    }
    case 0xd3: {
      const v = view.getInt32(pos) * 0x1_0000_0000 + view.getUint32(pos + 4);
      pos += 8;
      return v;
    }
    case 0xd4:
      return readExt(1, depth);
    case 0xd5:
      return readExt(2, depth);
    case 0xd6:
      return readExt(4, depth);
    case 0xd7:
      return readExt(8, depth);
    case 0xd8:
      return readExt(16, depth);
    case 0xd9:
      return readString(u8());
    case 0xda:
      return readString(u16());
    case 0xdb:
      return readString(u32());
    case 0xdc:
      return readArray(u16(), depth);
    case 0xdd:
      return readArray(u32(), depth);
    case 0xde:
      return readMap(u16(), depth);
    case 0xdf:
      return readMap(u32(), depth);
    default:
      throw NOT_TAKEN_SIGNAL; // 0xc1, never used
  }
}

function u8(): number {
  if (pos >= end) throw NOT_TAKEN_SIGNAL;
  return bytes[pos++];
}

function u16(): number {
  const v = view.getUint16(pos);
  pos += 2;
  return v;
}

function u32(): number {
  const v = view.getUint32(pos);
  pos += 4;
  return v;
}

function readArray(n: number, depth: number): unknown[] {
  // Every element takes at least a byte: a declared length beyond the bytes left allocates nothing.
  if (depth === 0 || n > end - pos) throw NOT_TAKEN_SIGNAL;
  const a: unknown[] = [];
  let i = 0;
  // Vectors: float64 elements need no dispatch.
  while (i < n && bytes[pos] === 0xcb && pos + 9 <= end) {
    a.push(view.getFloat64(pos + 1));
    pos += 9;
    i++;
  }
  for (; i < n; i++) a.push(read(depth - 1));
  return a;
}

// Shapes. Maps come in a few layouts that repeat thousands of times (every state of a batch has the
// same keys in the same order). For each entry count (up to SHAPED_MAX_KEYS) and depth, the keys of
// the last map seen there are kept: a key that is the expected one is checked byte by byte against
// it, with no hashing, and a layout met SHAPE_COMPILE_AFTER times in a row gets a builder, a function
// that creates the object as one literal (one allocation of the final layout, instead of a property
// added by name per key). Nothing else changes: the builder makes what the keyed stores would.

const SHAPED_MAX_KEYS = 16;
const SHAPE_DEPTHS = 64;
/** A builder costs a compilation, so a layout earns it by repeating (no churn from varied maps). */
const SHAPE_COMPILE_AFTER = 64;

type Builder = (values: unknown[], at: number) => Record<string, unknown>;

interface Shape {
  readonly keys: readonly string[];
  seen: number;
  build: Builder | undefined;
}

const shapes: (Shape | undefined)[] = new Array<Shape | undefined>((SHAPED_MAX_KEYS + 1) * SHAPE_DEPTHS).fill(undefined);

/** Keys and values of the maps being decoded, innermost last (a map takes its n slots from `top`). */
const keyStack: (string | number)[] = [];
const valueStack: unknown[] = [];
let top = 0;
let topMax = 0;

/** False once the runtime refused to compile (code generation from strings disallowed): keyed stores then. */
let canCompile = true;

/** Keys are strings the decoder made: never `__proto__` (refused), quoted by JSON, which JavaScript reads. */
function compile(keys: readonly string[]): Builder | undefined {
  if (!canCompile) return undefined;
  const fields = keys.map((k, i) => `${JSON.stringify(k)}: v[at + ${i}]`).join(', ');
  try {
    return new Function('v', 'at', `return { ${fields} };`) as Builder;
  } catch {
    canCompile = false;
    return undefined;
  }
}

/** Whether the next key is `expected`, ASCII as a fixstr (what encoders write for short keys); if so, it is read. */
function isNextKey(expected: string): boolean {
  const n = expected.length;
  if (n > 31 || bytes[pos] !== (0xa0 | n) || pos + 1 + n > end) return false;
  const start = pos + 1;
  for (let i = 0; i < n; i++) {
    const c = expected.charCodeAt(i);
    if (c >= 0x80 || bytes[start + i] !== c) return false; // ASCII only: one byte per character
  }
  pos = start + n;
  return true;
}

/**
 * A key a shape may hold: what isNextKey can match (ASCII, at most 31 characters), so that a shape
 * never holds more than a few hundred bytes whatever keys arrive.
 */
function isShapeKey(key: string | number): boolean {
  if (typeof key !== 'string' || key.length > 31) return false;
  for (let i = 0; i < key.length; i++) if (key.charCodeAt(i) >= 0x80) return false;
  return true;
}

function readMap(n: number, depth: number): Record<string, unknown> {
  if (depth === 0 || n * 2 > end - pos) throw NOT_TAKEN_SIGNAL;
  if (n === 0) return {};
  const slot = n <= SHAPED_MAX_KEYS ? n * SHAPE_DEPTHS + (depth % SHAPE_DEPTHS) : -1;
  const shape = slot < 0 ? undefined : shapes[slot];
  const at = top;
  top += n;
  if (top > topMax) topMax = top;
  let same = shape !== undefined;
  let shapeable = slot >= 0;
  for (let i = 0; i < n; i++) {
    let key: string | number;
    if (same && isNextKey(shape!.keys[i])) key = shape!.keys[i];
    else {
      same = false;
      key = readKey();
      if (shapeable && !isShapeKey(key)) shapeable = false;
    }
    keyStack[at + i] = key;
    valueStack[at + i] = read(depth - 1);
  }
  top = at;
  if (same) {
    if (shape!.build === undefined && ++shape!.seen >= SHAPE_COMPILE_AFTER) shape!.build = compile(shape!.keys);
    if (shape!.build !== undefined) return shape!.build(valueStack, at);
  } else if (shapeable) {
    shapes[slot] = { keys: keyStack.slice(at, at + n) as string[], seen: 0, build: undefined };
  }
  const o: Record<string, unknown> = {};
  for (let i = at; i < at + n; i++) o[keyStack[i]] = valueStack[i];
  return o;
}

/** A map key: a string (never `__proto__`) or a number; any other key is the reference decoder's to refuse. */
function readKey(): string | number {
  const head = bytes[pos];
  if (head >= 0xa0 && head < 0xc0) {
    pos++;
    return keyString(head - 0xa0);
  }
  if (head === 0xd9 || head === 0xda || head === 0xdb) {
    pos++;
    return keyString(head === 0xd9 ? u8() : head === 0xda ? u16() : u32());
  }
  if (head < 0x80 || head >= 0xe0 || (head >= 0xca && head <= 0xd3)) return read(0) as number;
  throw NOT_TAKEN_SIGNAL;
}

function keyString(n: number): string {
  if (n > end - pos) throw NOT_TAKEN_SIGNAL;
  const key = n > 0 && n <= CACHED_MAX_BYTES ? (keys.get(bytes, pos, n) ?? decodeUtf8(pos, n)) : n === 0 ? '' : decodeUtf8(pos, n);
  pos += n;
  if (key === '__proto__') throw NOT_TAKEN_SIGNAL;
  return key;
}

function readBin(n: number): Uint8Array {
  if (n > end - pos) throw NOT_TAKEN_SIGNAL;
  const b = bytes.subarray(pos, pos + n);
  pos += n;
  return b;
}

/** An ext value counts as a level of nesting (it decodes to an object), as in the depth check before. */
function readExt(n: number, depth: number): unknown {
  if (depth === 0 || n + 1 > end - pos) throw NOT_TAKEN_SIGNAL;
  const type = view.getInt8(pos);
  const data = bytes.subarray(pos + 1, pos + 1 + n);
  pos += 1 + n;
  return ExtensionCodec.defaultCodec.decode(data, type, undefined);
}

function readString(n: number): string {
  if (n > end - pos) throw NOT_TAKEN_SIGNAL;
  const start = pos;
  pos += n;
  if (n === 0) return '';
  if (n > CACHED_MAX_BYTES) return decodeUtf8(start, n);
  return values.get(bytes, start, n) ?? decodeUtf8(start, n);
}

/** Strict UTF-8. Invalid bytes, and a leading byte order mark (kept or dropped by length before), are not taken. */
function decodeUtf8(start: number, n: number): string {
  if (n >= 3 && bytes[start] === 0xef && bytes[start + 1] === 0xbb && bytes[start + 2] === 0xbf) throw NOT_TAKEN_SIGNAL;
  try {
    return utf8.decode(bytes.subarray(start, start + n));
  } catch {
    throw NOT_TAKEN_SIGNAL;
  }
}
