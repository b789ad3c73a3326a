// The MessagePack hub protocol: each message is a MessagePack array behind a VarInt length prefix.
// Layouts (HubProtocol.md): [1, headers, invocationId|nil, target, args, streamIds?], [2, headers, id, item],
// [3, headers, id, resultKind(1 error, 2 void, 3 result), value?], [4, headers, id, target, args, streamIds?],
// [5, headers, id], [6], [7, error|nil, allowReconnect?], [8, sequenceId], [9, sequenceId].
import { Decoder, Encoder } from '@msgpack/msgpack';
import { MessageType, type HubMessage } from '../messages';
import { ProtocolError } from '../errors';
import { LengthPrefixedReader, lengthPrefixed, varIntLength, writeVarInt } from '../framing';
import {
  type HubProtocolCodec,
  type MessageReader,
  describe,
  expectArray,
  expectInteger,
  expectOptionalString,
  expectStreamIds,
  expectString,
  isPlainRecord,
  runSlices,
  runSlicesPaced,
  SLICE_ELEMENTS,
  type Slices,
} from './protocol';
import { MAX_JSON_DEPTH } from './json';
import { PreEncoded } from '../pre-encoded';
import { NOT_TAKEN, decodeMessagePack } from './messagepack-decode';

const encoder = new Encoder({ ignoreUndefined: false });
const decoder = new Decoder();
const NO_HEADERS = {};
const NO_STREAMS: string[] = [];
/** The Completion's result kind, the element after its invocation id. */
const ResultKind = { Error: 1, Void: 2, NonVoid: 3 } as const;

function expectLength(a: unknown[], min: number, name: string): void {
  if (a.length < min) {
    throw new ProtocolError(`Invalid ${name} message: expected at least ${min} array elements, got ${a.length}.`);
  }
}

/** True when arrays/maps nest deeper than `limit` (recurses at most limit + 1 levels; allocates nothing). */
function deeperThan(value: unknown, limit: number): boolean {
  if (typeof value !== 'object' || value === null || ArrayBuffer.isView(value)) return false;
  if (limit === 0) return true;
  if (Array.isArray(value)) {
    for (let i = 0; i < value.length; i++) if (deeperThan(value[i], limit - 1)) return true;
    return false;
  }
  if (value instanceof Map) {
    for (const child of value.values()) if (deeperThan(child, limit - 1)) return true;
    return false;
  }
  // Decoded maps are plain objects: their keys are their own.
  for (const key in value) if (deeperThan((value as Record<string, unknown>)[key], limit - 1)) return true;
  return false;
}

/**
 * The reference decoding: @msgpack/msgpack's Decoder, then a walk for the depth limit. It runs on
 * whatever the fast decoder does not take, so it is what states every problem of a refused message.
 */
export function decodeMessagePackReference(bytes: Uint8Array): unknown {
  let value: unknown;
  try {
    value = decoder.decode(bytes);
  } catch (e) {
    throw new ProtocolError(`Invalid MessagePack message: ${(e as Error).message}`);
  }
  // The decoder itself does not recurse, but everything after it (argument checks, schemas, echoes) does.
  if (deeperThan(value, MAX_JSON_DEPTH)) {
    throw new ProtocolError(`Invalid MessagePack message: nested deeper than ${MAX_JSON_DEPTH} levels of arrays and maps (MAX_JSON_DEPTH).`);
  }
  return value;
}

/** The value of one message: the fast decoder's, else the reference decoder's (or its ProtocolError). */
export function decodeMessagePackValue(bytes: Uint8Array): unknown {
  const value = decodeMessagePack(bytes, MAX_JSON_DEPTH);
  return value === NOT_TAKEN ? decodeMessagePackReference(bytes) : value;
}

export function parseMessagePackMessage(bytes: Uint8Array): HubMessage | undefined {
  return messageOf(decodeMessagePackValue(bytes));
}

/** The HubMessage of a decoded message, or undefined for a newer message type (ignored). */
export function messageOf(value: unknown): HubMessage | undefined {
  if (!Array.isArray(value) || value.length === 0) {
    throw new ProtocolError(`Invalid MessagePack message: expected a non-empty array, got ${describe(value)}.`);
  }
  const a = value as unknown[];
  const type = a[0];
  switch (type) {
    case MessageType.Invocation:
      expectLength(a, 5, 'Invocation');
      return {
        type: MessageType.Invocation,
        invocationId: expectOptionalString(a[2], 'invocationId', 'Invocation'),
        target: expectString(a[3], 'target', 'Invocation'),
        arguments: expectArray(a[4], 'arguments', 'Invocation'),
        streamIds: expectStreamIds(a[5], 'Invocation'),
      };
    case MessageType.StreamItem:
      expectLength(a, 4, 'StreamItem');
      return { type: MessageType.StreamItem, invocationId: expectString(a[2], 'invocationId', 'StreamItem'), item: a[3] };
    case MessageType.Completion: {
      expectLength(a, 4, 'Completion');
      const invocationId = expectString(a[2], 'invocationId', 'Completion');
      const kind = a[3];
      if (kind === ResultKind.Error) {
        expectLength(a, 5, 'Completion');
        return { type: MessageType.Completion, invocationId, error: expectString(a[4], 'error', 'Completion'), hasResult: false };
      }
      if (kind === ResultKind.Void) return { type: MessageType.Completion, invocationId, hasResult: false };
      if (kind === ResultKind.NonVoid) {
        expectLength(a, 5, 'Completion');
        return { type: MessageType.Completion, invocationId, hasResult: true, result: a[4] };
      }
      throw new ProtocolError(`Invalid Completion message: 'resultKind' must be 1, 2 or 3, got ${String(kind)}.`);
    }
    case MessageType.StreamInvocation:
      expectLength(a, 5, 'StreamInvocation');
      return {
        type: MessageType.StreamInvocation,
        invocationId: expectString(a[2], 'invocationId', 'StreamInvocation'),
        target: expectString(a[3], 'target', 'StreamInvocation'),
        arguments: expectArray(a[4], 'arguments', 'StreamInvocation'),
        streamIds: expectStreamIds(a[5], 'StreamInvocation'),
      };
    case MessageType.CancelInvocation:
      expectLength(a, 3, 'CancelInvocation');
      return { type: MessageType.CancelInvocation, invocationId: expectString(a[2], 'invocationId', 'CancelInvocation') };
    case MessageType.Ping:
      return { type: MessageType.Ping };
    case MessageType.Close:
      return { type: MessageType.Close, error: expectOptionalString(a[1], 'error', 'Close'), allowReconnect: a[2] === true };
    case MessageType.Ack:
      expectLength(a, 2, 'Ack');
      return { type: MessageType.Ack, sequenceId: expectInteger(a[1], 'sequenceId', 'Ack') };
    case MessageType.Sequence:
      expectLength(a, 2, 'Sequence');
      return { type: MessageType.Sequence, sequenceId: expectInteger(a[1], 'sequenceId', 'Sequence') };
    default:
      if (typeof type !== 'number') {
        throw new ProtocolError(`Invalid MessagePack message: the message type must be a number, got ${describe(type)}.`);
      }
      return undefined; // newer message types are ignored
  }
}

function toArray(m: HubMessage): unknown[] {
  switch (m.type) {
    case MessageType.Invocation:
      // Six elements, streamIds always present (as ASP.NET Core writes; some clients read index 5).
      return [MessageType.Invocation, NO_HEADERS, m.invocationId ?? null, m.target, m.arguments, m.streamIds ?? NO_STREAMS];
    case MessageType.StreamItem:
      return [MessageType.StreamItem, NO_HEADERS, m.invocationId, m.item ?? null];
    case MessageType.Completion:
      if (m.error !== undefined) return [MessageType.Completion, NO_HEADERS, m.invocationId, ResultKind.Error, m.error];
      if (m.hasResult) return [MessageType.Completion, NO_HEADERS, m.invocationId, ResultKind.NonVoid, m.result ?? null];
      return [MessageType.Completion, NO_HEADERS, m.invocationId, ResultKind.Void];
    case MessageType.StreamInvocation:
      return [MessageType.StreamInvocation, NO_HEADERS, m.invocationId, m.target, m.arguments, m.streamIds ?? []];
    case MessageType.CancelInvocation:
      return [MessageType.CancelInvocation, NO_HEADERS, m.invocationId];
    case MessageType.Ping:
      return [MessageType.Ping];
    case MessageType.Close:
      return [MessageType.Close, m.error ?? null, m.allowReconnect === true];
    case MessageType.Ack:
      return [MessageType.Ack, m.sequenceId];
    case MessageType.Sequence:
      return [MessageType.Sequence, m.sequenceId];
  }
}

class MessagePackReader implements MessageReader {
  private readonly frames: LengthPrefixedReader;
  constructor(maxMessageSize: number) {
    this.frames = new LengthPrefixedReader(maxMessageSize);
  }
  feed(chunk: Buffer, onMessage: (message: HubMessage) => void): void {
    this.frames.feed(chunk, (bytes) => {
      const message = parseMessagePackMessage(bytes);
      if (message) onMessage(message);
    });
  }
}

const PING = lengthPrefixed(encoder.encode([MessageType.Ping]));

/** A MessagePack map or array header for `n` entries (fix, 16- or 32-bit form). */
function containerHeader(n: number, kind: 'map' | 'array'): Buffer {
  const [fix, b16, b32] = kind === 'map' ? [0x80, 0xde, 0xdf] : [0x90, 0xdc, 0xdd];
  if (n < 16) return Buffer.from([fix | n]);
  if (n < 0x10000) return Buffer.from([b16, n >> 8, n & 0xff]);
  const b = Buffer.allocUnsafe(5);
  b[0] = b32;
  b.writeUInt32BE(n, 1);
  return b;
}

function wrap(bytes: Uint8Array): Buffer {
  return Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength);
}

/**
 * The MessagePack of a value, a plain object's fields one by one and large arrays slice by slice (a
 * yield between slices). A PreEncoded field or element is spliced in as its own MessagePack bytes.
 */
function* messagePackSlices(value: unknown): Slices {
  if (value instanceof PreEncoded) return [...value.chunks(messagePackProtocol)];
  if (!isPlainRecord(value)) return [wrap(encoder.encode(value))];
  const keys = Object.keys(value);
  const parts: Buffer[] = [containerHeader(keys.length, 'map')];
  for (const key of keys) {
    const field = value[key];
    parts.push(wrap(encoder.encode(key)));
    if (field instanceof PreEncoded) {
      parts.push(field.encoded(messagePackProtocol));
      continue;
    }
    if (!Array.isArray(field) || (field.length <= SLICE_ELEMENTS && !field.some((e) => e instanceof PreEncoded))) {
      parts.push(wrap(encoder.encode(field)));
      continue;
    }
    parts.push(containerHeader(field.length, 'array'));
    for (let i = 0; i < field.length; i += SLICE_ELEMENTS) {
      if (i > 0) yield;
      const end = Math.min(field.length, i + SLICE_ELEMENTS);
      const slice: Buffer[] = [];
      for (let k = i; k < end; k++) {
        const item: unknown = field[k];
        slice.push(item instanceof PreEncoded ? item.encoded(messagePackProtocol) : wrap(encoder.encode(item)));
      }
      parts.push(Buffer.concat(slice));
    }
  }
  return parts;
}

/** MessagePack nil: one byte, the last one of [3, headers, id, 3, nil]. */
const NIL = 0xc0;

/**
 * A Completion around a shared, already encoded result: [3, {}, id, NonVoid, <value bytes>]. The head
 * is the Completion encoded with nil as its result, less that last byte.
 */
function preEncodedCompletion(invocationId: string, value: readonly Buffer[]): Buffer[] {
  const head = encoder.encode([MessageType.Completion, NO_HEADERS, invocationId, ResultKind.NonVoid, null]);
  if (head[head.length - 1] !== NIL) throw new Error('MessagePack: unexpected Completion layout');
  let valueLength = 0;
  for (const chunk of value) valueLength += chunk.length;
  const size = head.length - 1 + valueLength;
  const prefix = varIntLength(size);
  const out = Buffer.allocUnsafe(prefix + head.length - 1);
  writeVarInt(size, out, 0);
  out.set(head.subarray(0, head.length - 1), prefix);
  return [out, ...value];
}

export const messagePackProtocol: HubProtocolCodec = {
  name: 'messagepack',
  transferFormat: 'Binary',
  maxVersion: 2,
  createReader: (max) => new MessagePackReader(max),
  write(message: HubMessage): Buffer {
    if (message.type === MessageType.Ping) return PING;
    const split = messagePackProtocol.writeSplit!(message);
    if (split) return Buffer.concat(split);
    // encodeSharedRef avoids one copy; lengthPrefixed copies the bytes out before the next encode.
    return lengthPrefixed(encoder.encodeSharedRef(toArray(message)));
  },
  writeSplit(message: HubMessage): Buffer[] | undefined {
    if (message.type !== MessageType.Completion || message.error !== undefined || !message.hasResult || !(message.result instanceof PreEncoded)) return undefined;
    return preEncodedCompletion(message.invocationId, message.result.chunks(messagePackProtocol));
  },
  encodeValue(value: unknown): Buffer {
    const chunks = runSlices(messagePackSlices(value ?? null));
    return chunks.length === 1 ? chunks[0] : Buffer.concat(chunks);
  },
  encodeValueSliced: (value, pause) => runSlicesPaced(messagePackSlices(value ?? null), pause),
};
