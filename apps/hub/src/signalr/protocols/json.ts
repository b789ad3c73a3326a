// The JSON hub protocol: one JSON object per record, each record terminated by 0x1E.
// Outgoing messages never carry a `headers` field (some clients reject it).
import { MessageType, type HubMessage } from '../messages';
import { ProtocolError } from '../errors';
import { RecordReader } from '../framing';
import { PreEncoded } from '../pre-encoded';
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

/** Message names by type, for error texts. */
const NAMES: Readonly<Record<number, string>> = Object.fromEntries(Object.entries(MessageType).map(([name, type]) => [type, name]));

/** Deepest nesting of arrays and objects a JSON message may have (JSON.parse recurses per level). */
export const MAX_JSON_DEPTH = 64;

const QUOTE = 0x22;
const BACKSLASH = 0x5c;
const OPEN_BRACKET = 0x5b;
const OPEN_BRACE = 0x7b;
const CLOSE_BRACKET = 0x5d;
const CLOSE_BRACE = 0x7d;

/**
 * True when the JSON text nests arrays/objects deeper than `limit`. One pass over the bytes, before
 * JSON.parse, whose recursion a deep enough text would otherwise exhaust. Works on UTF-8 bytes as on
 * strings: every byte it looks at is ASCII, and no byte of a multi-byte character is.
 */
export function nestsDeeperThan(record: Buffer | string, limit: number): boolean {
  const text = typeof record === 'string';
  const n = record.length;
  let depth = 0;
  let inString = false;
  for (let i = 0; i < n; i++) {
    const c = text ? (record as string).charCodeAt(i) : (record as Buffer)[i];
    if (inString) {
      if (c === BACKSLASH) i++;
      else if (c === QUOTE) inString = false;
    } else if (c === QUOTE) {
      inString = true;
    } else if (c === OPEN_BRACKET || c === OPEN_BRACE) {
      if (++depth > limit) return true;
    } else if (c === CLOSE_BRACKET || c === CLOSE_BRACE) {
      depth--;
    }
  }
  return false;
}

export function parseJsonMessage(record: Buffer | string): HubMessage | undefined {
  if (nestsDeeperThan(record, MAX_JSON_DEPTH)) {
    throw new ProtocolError(`Invalid JSON message: nested deeper than ${MAX_JSON_DEPTH} levels of arrays and objects (MAX_JSON_DEPTH).`);
  }
  let value: unknown;
  try {
    value = JSON.parse(typeof record === 'string' ? record : record.toString('utf8'));
  } catch (e) {
    throw new ProtocolError(`Invalid JSON message: ${(e as Error).message}`);
  }
  if (typeof value !== 'object' || value === null || Array.isArray(value)) {
    throw new ProtocolError(`Invalid JSON message: expected an object, got ${describe(value)}.`);
  }
  return fromObject(value as Record<string, unknown>);
}

function fromObject(o: Record<string, unknown>): HubMessage | undefined {
  const type = o.type;
  if (typeof type !== 'number') {
    throw new ProtocolError(`Invalid message: 'type' must be a number, got ${describe(type)}.`);
  }
  const name = NAMES[type];
  switch (type) {
    case MessageType.Invocation:
      return {
        type: MessageType.Invocation,
        invocationId: expectOptionalString(o.invocationId, 'invocationId', name),
        target: expectString(o.target, 'target', name),
        arguments: expectArray(o.arguments, 'arguments', name),
        streamIds: expectStreamIds(o.streamIds, name),
      };
    case MessageType.StreamItem:
      return { type: MessageType.StreamItem, invocationId: expectString(o.invocationId, 'invocationId', name), item: o.item };
    case MessageType.Completion: {
      const invocationId = expectString(o.invocationId, 'invocationId', name);
      if (o.error !== undefined && o.error !== null) {
        return { type: MessageType.Completion, invocationId, error: expectString(o.error, 'error', name), hasResult: false };
      }
      const hasResult = Object.prototype.hasOwnProperty.call(o, 'result');
      return { type: MessageType.Completion, invocationId, hasResult, result: o.result };
    }
    case MessageType.StreamInvocation:
      return {
        type: MessageType.StreamInvocation,
        invocationId: expectString(o.invocationId, 'invocationId', name),
        target: expectString(o.target, 'target', name),
        arguments: expectArray(o.arguments, 'arguments', name),
        streamIds: expectStreamIds(o.streamIds, name),
      };
    case MessageType.CancelInvocation:
      return { type: MessageType.CancelInvocation, invocationId: expectString(o.invocationId, 'invocationId', name) };
    case MessageType.Ping:
      return { type: MessageType.Ping };
    case MessageType.Close:
      return {
        type: MessageType.Close,
        error: expectOptionalString(o.error, 'error', name),
        allowReconnect: o.allowReconnect === true,
      };
    case MessageType.Ack:
      return { type: MessageType.Ack, sequenceId: expectInteger(o.sequenceId, 'sequenceId', name) };
    case MessageType.Sequence:
      return { type: MessageType.Sequence, sequenceId: expectInteger(o.sequenceId, 'sequenceId', name) };
    default:
      return undefined; // newer message types are ignored, as the spec asks
  }
}

/** The JSON text of a message, without the record separator. */
export function jsonText(m: HubMessage): string {
  switch (m.type) {
    case MessageType.Invocation: {
      const o: Record<string, unknown> = { type: MessageType.Invocation };
      if (m.invocationId !== undefined) o.invocationId = m.invocationId;
      o.target = m.target;
      o.arguments = m.arguments;
      if (m.streamIds && m.streamIds.length > 0) o.streamIds = m.streamIds;
      return JSON.stringify(o);
    }
    case MessageType.StreamItem:
      return JSON.stringify({ type: MessageType.StreamItem, invocationId: m.invocationId, item: m.item ?? null });
    case MessageType.Completion:
      if (m.error !== undefined) return JSON.stringify({ type: MessageType.Completion, invocationId: m.invocationId, error: m.error });
      if (m.hasResult && m.result instanceof PreEncoded) return `${completionHead(m.invocationId)}${m.result.encoded(jsonProtocol).toString('utf8')}}`;
      if (m.hasResult) return JSON.stringify({ type: MessageType.Completion, invocationId: m.invocationId, result: m.result ?? null });
      return JSON.stringify({ type: MessageType.Completion, invocationId: m.invocationId });
    case MessageType.StreamInvocation:
      return JSON.stringify({
        type: MessageType.StreamInvocation,
        invocationId: m.invocationId,
        target: m.target,
        arguments: m.arguments,
        ...(m.streamIds && m.streamIds.length > 0 ? { streamIds: m.streamIds } : {}),
      });
    case MessageType.CancelInvocation:
      return JSON.stringify({ type: MessageType.CancelInvocation, invocationId: m.invocationId });
    case MessageType.Ping:
      return '{"type":6}';
    case MessageType.Close: {
      const o: Record<string, unknown> = { type: MessageType.Close };
      if (m.error !== undefined) o.error = m.error;
      if (m.allowReconnect) o.allowReconnect = true;
      return JSON.stringify(o);
    }
    case MessageType.Ack:
      return `{"type":8,"sequenceId":${m.sequenceId}}`;
    case MessageType.Sequence:
      return `{"type":9,"sequenceId":${m.sequenceId}}`;
  }
}

class JsonReader implements MessageReader {
  private readonly records: RecordReader;
  constructor(maxMessageSize: number) {
    this.records = new RecordReader(maxMessageSize);
  }
  feed(chunk: Buffer, onMessage: (message: HubMessage) => void): void {
    this.records.feed(chunk, (record) => {
      const message = parseJsonMessage(record);
      if (message) onMessage(message);
    });
  }
}

const PING = Buffer.from('{"type":6}\x1e');
const COMPLETION_TAIL = Buffer.from('}\x1e');

/** A Completion up to its result's value: what differs per caller of a shared result. */
function completionHead(invocationId: string): string {
  return `{"type":3,"invocationId":${JSON.stringify(invocationId)},"result":`;
}

/**
 * The JSON text JSON.stringify gives, built field by field and slice by slice (a yield between slices).
 * A PreEncoded field or array element (shared bytes of its own: one agent of a snapshot, say) is
 * spliced in as its JSON bytes, encoded once for every value that holds it.
 */
function* jsonSlices(value: unknown): Slices {
  if (value instanceof PreEncoded) return [...value.chunks(jsonProtocol)];
  if (!isPlainRecord(value)) return [plainJson(value)];
  const parts: Buffer[] = [];
  let text = '{';
  for (const key of Object.keys(value)) {
    const field = value[key];
    if (field === undefined || typeof field === 'function' || typeof field === 'symbol') continue;
    text += `${text === '{' ? '' : ','}${JSON.stringify(key)}:`;
    const spliced = field instanceof PreEncoded;
    const sliced = Array.isArray(field) && isPlainArray(field) && (field.length > SLICE_ELEMENTS || field.some((e) => e instanceof PreEncoded));
    if (!spliced && !sliced) {
      text += JSON.stringify(field);
      continue;
    }
    parts.push(Buffer.from(text, 'utf8'));
    if (spliced) {
      parts.push(field.encoded(jsonProtocol));
      text = '';
      continue;
    }
    const items = field as unknown[];
    parts.push(OPEN_ARRAY);
    for (let i = 0; i < items.length; i += SLICE_ELEMENTS) {
      if (i > 0) yield;
      const end = Math.min(items.length, i + SLICE_ELEMENTS);
      const slice: Buffer[] = [];
      for (let k = i; k < end; k++) {
        if (k > 0) slice.push(COMMA);
        const item = items[k];
        slice.push(item instanceof PreEncoded ? item.encoded(jsonProtocol) : plainJson(item));
      }
      parts.push(Buffer.concat(slice));
    }
    text = ']';
  }
  parts.push(Buffer.from(text + '}', 'utf8'));
  return parts;
}

const OPEN_ARRAY = Buffer.from('[');
const COMMA = Buffer.from(',');

/** JSON.stringify's text of a value outside an object (undefined and functions are null, as in arrays). */
function plainJson(value: unknown): Buffer {
  return Buffer.from(JSON.stringify(value) ?? 'null', 'utf8');
}

function isPlainArray(a: unknown[]): boolean {
  return Object.getPrototypeOf(a) === Array.prototype && typeof (a as { toJSON?: unknown }).toJSON !== 'function';
}

/** The JSON text of a value; undefined is null, as in a Completion's result. */
function encodeJsonValue(value: unknown): Buffer {
  const chunks = runSlices(jsonSlices(value ?? null));
  return chunks.length === 1 ? chunks[0] : Buffer.concat(chunks);
}

export const jsonProtocol: HubProtocolCodec = {
  name: 'json',
  transferFormat: 'Text',
  maxVersion: 2,
  createReader: (max) => new JsonReader(max),
  write(message: HubMessage): Buffer {
    if (message.type === MessageType.Ping) return PING;
    const split = jsonProtocol.writeSplit!(message);
    // One copy of the shared bytes per caller (transports that take parts get none), never a re-encoding.
    if (split) return Buffer.concat(split);
    return Buffer.from(jsonText(message) + '\x1e', 'utf8');
  },
  writeSplit(message: HubMessage): Buffer[] | undefined {
    if (message.type !== MessageType.Completion || message.error !== undefined || !message.hasResult || !(message.result instanceof PreEncoded)) return undefined;
    return [Buffer.from(completionHead(message.invocationId), 'utf8'), ...message.result.chunks(jsonProtocol), COMPLETION_TAIL];
  },
  encodeValue: encodeJsonValue,
  encodeValueSliced: (value, pause) => runSlicesPaced(jsonSlices(value ?? null), pause),
};
