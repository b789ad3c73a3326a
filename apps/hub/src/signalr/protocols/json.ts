// The JSON hub protocol: one JSON object per record, each record terminated by 0x1E.
// Outgoing messages never carry a `headers` field (some clients reject it).
import type { HubMessage } from '../messages';
import { ProtocolError } from '../errors';
import { RecordReader } from '../framing';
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

const NAMES = ['', 'Invocation', 'StreamItem', 'Completion', 'StreamInvocation', 'CancelInvocation', 'Ping', 'Close', 'Ack', 'Sequence'];

export function parseJsonMessage(record: Buffer | string): HubMessage | undefined {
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
    case 1:
      return {
        type: 1,
        invocationId: expectOptionalString(o.invocationId, 'invocationId', name),
        target: expectString(o.target, 'target', name),
        arguments: expectArray(o.arguments, 'arguments', name),
        streamIds: expectStreamIds(o.streamIds, name),
      };
    case 2:
      return { type: 2, invocationId: expectString(o.invocationId, 'invocationId', name), item: o.item };
    case 3: {
      const invocationId = expectString(o.invocationId, 'invocationId', name);
      if (o.error !== undefined && o.error !== null) {
        return { type: 3, invocationId, error: expectString(o.error, 'error', name), hasResult: false };
      }
      const hasResult = Object.prototype.hasOwnProperty.call(o, 'result');
      return { type: 3, invocationId, hasResult, result: o.result };
    }
    case 4:
      return {
        type: 4,
        invocationId: expectString(o.invocationId, 'invocationId', name),
        target: expectString(o.target, 'target', name),
        arguments: expectArray(o.arguments, 'arguments', name),
        streamIds: expectStreamIds(o.streamIds, name),
      };
    case 5:
      return { type: 5, invocationId: expectString(o.invocationId, 'invocationId', name) };
    case 6:
      return { type: 6 };
    case 7:
      return {
        type: 7,
        error: expectOptionalString(o.error, 'error', name),
        allowReconnect: o.allowReconnect === true,
      };
    case 8:
      return { type: 8, sequenceId: expectInteger(o.sequenceId, 'sequenceId', name) };
    case 9:
      return { type: 9, sequenceId: expectInteger(o.sequenceId, 'sequenceId', name) };
    default:
      return undefined; // newer message types are ignored, as the spec asks
  }
}

/** The JSON text of a message, without the record separator. */
export function jsonText(m: HubMessage): string {
  switch (m.type) {
    case 1: {
      const o: Record<string, unknown> = { type: 1 };
      if (m.invocationId !== undefined) o.invocationId = m.invocationId;
      o.target = m.target;
      o.arguments = m.arguments;
      if (m.streamIds && m.streamIds.length > 0) o.streamIds = m.streamIds;
      return JSON.stringify(o);
    }
    case 2:
      return JSON.stringify({ type: 2, invocationId: m.invocationId, item: m.item ?? null });
    case 3:
      if (m.error !== undefined) return JSON.stringify({ type: 3, invocationId: m.invocationId, error: m.error });
      if (m.hasResult) return JSON.stringify({ type: 3, invocationId: m.invocationId, result: m.result ?? null });
      return JSON.stringify({ type: 3, invocationId: m.invocationId });
    case 4:
      return JSON.stringify({
        type: 4,
        invocationId: m.invocationId,
        target: m.target,
        arguments: m.arguments,
        ...(m.streamIds && m.streamIds.length > 0 ? { streamIds: m.streamIds } : {}),
      });
    case 5:
      return JSON.stringify({ type: 5, invocationId: m.invocationId });
    case 6:
      return '{"type":6}';
    case 7: {
      const o: Record<string, unknown> = { type: 7 };
      if (m.error !== undefined) o.error = m.error;
      if (m.allowReconnect) o.allowReconnect = true;
      return JSON.stringify(o);
    }
    case 8:
      return `{"type":8,"sequenceId":${m.sequenceId}}`;
    case 9:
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

export const jsonProtocol: HubProtocolCodec = {
  name: 'json',
  transferFormat: 'Text',
  maxVersion: 2,
  createReader: (max) => new JsonReader(max),
  write(message: HubMessage): Buffer {
    if (message.type === 6) return PING;
    return Buffer.from(jsonText(message) + '\x1e', 'utf8');
  },
};
