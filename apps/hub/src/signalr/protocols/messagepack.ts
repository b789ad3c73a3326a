// The MessagePack hub protocol: each message is a MessagePack array behind a VarInt length prefix.
// Layouts (HubProtocol.md): [1, headers, invocationId|nil, target, args, streamIds?], [2, headers, id, item],
// [3, headers, id, resultKind(1 error, 2 void, 3 result), value?], [4, headers, id, target, args, streamIds?],
// [5, headers, id], [6], [7, error|nil, allowReconnect?], [8, sequenceId], [9, sequenceId].
import { Decoder, Encoder } from '@msgpack/msgpack';
import type { HubMessage } from '../messages';
import { ProtocolError } from '../errors';
import { LengthPrefixedReader, lengthPrefixed } from '../framing';
import {
  type HubProtocolCodec,
  type MessageReader,
  describe,
  expectArray,
  expectInteger,
  expectOptionalString,
  expectStreamIds,
  expectString,
} from './protocol';

const encoder = new Encoder({ ignoreUndefined: false });
const decoder = new Decoder();
const NO_HEADERS = {};
const NO_STREAMS: string[] = [];

function expectLength(a: unknown[], min: number, name: string): void {
  if (a.length < min) {
    throw new ProtocolError(`Invalid ${name} message: expected at least ${min} array elements, got ${a.length}.`);
  }
}

export function parseMessagePackMessage(bytes: Uint8Array): HubMessage | undefined {
  let value: unknown;
  try {
    value = decoder.decode(bytes);
  } catch (e) {
    throw new ProtocolError(`Invalid MessagePack message: ${(e as Error).message}`);
  }
  if (!Array.isArray(value) || value.length === 0) {
    throw new ProtocolError(`Invalid MessagePack message: expected a non-empty array, got ${describe(value)}.`);
  }
  const a = value as unknown[];
  const type = a[0];
  switch (type) {
    case 1:
      expectLength(a, 5, 'Invocation');
      return {
        type: 1,
        invocationId: expectOptionalString(a[2], 'invocationId', 'Invocation'),
        target: expectString(a[3], 'target', 'Invocation'),
        arguments: expectArray(a[4], 'arguments', 'Invocation'),
        streamIds: expectStreamIds(a[5], 'Invocation'),
      };
    case 2:
      expectLength(a, 4, 'StreamItem');
      return { type: 2, invocationId: expectString(a[2], 'invocationId', 'StreamItem'), item: a[3] };
    case 3: {
      expectLength(a, 4, 'Completion');
      const invocationId = expectString(a[2], 'invocationId', 'Completion');
      const kind = a[3];
      if (kind === 1) {
        expectLength(a, 5, 'Completion');
        return { type: 3, invocationId, error: expectString(a[4], 'error', 'Completion'), hasResult: false };
      }
      if (kind === 2) return { type: 3, invocationId, hasResult: false };
      if (kind === 3) {
        expectLength(a, 5, 'Completion');
        return { type: 3, invocationId, hasResult: true, result: a[4] };
      }
      throw new ProtocolError(`Invalid Completion message: 'resultKind' must be 1, 2 or 3, got ${String(kind)}.`);
    }
    case 4:
      expectLength(a, 5, 'StreamInvocation');
      return {
        type: 4,
        invocationId: expectString(a[2], 'invocationId', 'StreamInvocation'),
        target: expectString(a[3], 'target', 'StreamInvocation'),
        arguments: expectArray(a[4], 'arguments', 'StreamInvocation'),
        streamIds: expectStreamIds(a[5], 'StreamInvocation'),
      };
    case 5:
      expectLength(a, 3, 'CancelInvocation');
      return { type: 5, invocationId: expectString(a[2], 'invocationId', 'CancelInvocation') };
    case 6:
      return { type: 6 };
    case 7:
      return { type: 7, error: expectOptionalString(a[1], 'error', 'Close'), allowReconnect: a[2] === true };
    case 8:
      expectLength(a, 2, 'Ack');
      return { type: 8, sequenceId: expectInteger(a[1], 'sequenceId', 'Ack') };
    case 9:
      expectLength(a, 2, 'Sequence');
      return { type: 9, sequenceId: expectInteger(a[1], 'sequenceId', 'Sequence') };
    default:
      if (typeof type !== 'number') {
        throw new ProtocolError(`Invalid MessagePack message: the message type must be a number, got ${describe(type)}.`);
      }
      return undefined; // newer message types are ignored
  }
}

function toArray(m: HubMessage): unknown[] {
  switch (m.type) {
    case 1:
      // Six elements, streamIds always present (as ASP.NET Core writes; some clients read index 5).
      return [1, NO_HEADERS, m.invocationId ?? null, m.target, m.arguments, m.streamIds ?? NO_STREAMS];
    case 2:
      return [2, NO_HEADERS, m.invocationId, m.item ?? null];
    case 3:
      if (m.error !== undefined) return [3, NO_HEADERS, m.invocationId, 1, m.error];
      if (m.hasResult) return [3, NO_HEADERS, m.invocationId, 3, m.result ?? null];
      return [3, NO_HEADERS, m.invocationId, 2];
    case 4:
      return [4, NO_HEADERS, m.invocationId, m.target, m.arguments, m.streamIds ?? []];
    case 5:
      return [5, NO_HEADERS, m.invocationId];
    case 6:
      return [6];
    case 7:
      return [7, m.error ?? null, m.allowReconnect === true];
    case 8:
      return [8, m.sequenceId];
    case 9:
      return [9, m.sequenceId];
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

const PING = lengthPrefixed(encoder.encode([6]));

export const messagePackProtocol: HubProtocolCodec = {
  name: 'messagepack',
  transferFormat: 'Binary',
  maxVersion: 2,
  createReader: (max) => new MessagePackReader(max),
  write(message: HubMessage): Buffer {
    if (message.type === 6) return PING;
    // encodeSharedRef avoids one copy; lengthPrefixed copies the bytes out before the next encode.
    return lengthPrefixed(encoder.encodeSharedRef(toArray(message)));
  },
};
