// Framing and message shapes for driving the SignalR layer over raw sockets, written from the protocol specs
// (HubProtocol.md, TransportProtocols.md), independent of the server's own code: JSON records end
// with 0x1E, MessagePack messages carry a VarInt length prefix.
import { decode, encode } from '@msgpack/msgpack';

export const RS = '\x1e';
const RS_BYTE = 0x1e;

/** One JSON record: the object's text followed by the record separator. */
export function jsonRecord(value: unknown): string {
  return JSON.stringify(value) + RS;
}

/** Splits text into complete records; returns them and the incomplete tail. */
export function splitRecords(buffered: Buffer): { records: Buffer[]; rest: Buffer } {
  const records: Buffer[] = [];
  let start = 0;
  for (;;) {
    const end = buffered.indexOf(RS_BYTE, start);
    if (end < 0) break;
    records.push(buffered.subarray(start, end));
    start = end + 1;
  }
  return { records, rest: buffered.subarray(start) };
}

export function varInt(size: number): Buffer {
  const bytes: number[] = [];
  do {
    let part = size & 0x7f;
    size = Math.floor(size / 128);
    if (size > 0) part |= 0x80;
    bytes.push(part);
  } while (size > 0);
  return Buffer.from(bytes);
}

/** A payload prefixed by its VarInt length. */
export function lengthPrefixed(payload: Uint8Array): Buffer {
  return Buffer.concat([varInt(payload.length), payload]);
}

/** One MessagePack hub message: the array encoded and length-prefixed. */
export function msgpackMessage(array: unknown[]): Buffer {
  return lengthPrefixed(encode(array));
}

/** Splits bytes into complete length-prefixed payloads; returns them and the incomplete tail. */
export function splitLengthPrefixed(buffered: Buffer): { payloads: Buffer[]; rest: Buffer } {
  const payloads: Buffer[] = [];
  let offset = 0;
  while (offset < buffered.length) {
    let size = 0;
    let shift = 0;
    let pos = offset;
    let complete = false;
    while (pos < buffered.length && shift < 35) {
      const byte = buffered[pos++];
      size += (byte & 0x7f) * 2 ** shift;
      shift += 7;
      if ((byte & 0x80) === 0) {
        complete = true;
        break;
      }
    }
    if (!complete || buffered.length - pos < size) break;
    payloads.push(buffered.subarray(pos, pos + size));
    offset = pos + size;
  }
  return { payloads, rest: buffered.subarray(offset) };
}

/** A hub message in one shape for both protocols (the JSON protocol's field names). */
export interface WireMessage {
  type: number;
  invocationId?: string;
  target?: string;
  arguments?: unknown[];
  streamIds?: string[];
  item?: unknown;
  result?: unknown;
  error?: string;
  allowReconnect?: boolean;
  sequenceId?: number;
  /** The decoded message as it came (an object for JSON, an array for MessagePack). */
  raw: unknown;
}

export function fromJson(record: Buffer): WireMessage {
  const o = JSON.parse(record.toString('utf8')) as Record<string, unknown>;
  return { ...(o as Omit<WireMessage, 'raw'>), raw: o };
}

/** Maps a MessagePack hub message array onto the JSON field names. */
export function fromMsgpack(payload: Buffer): WireMessage {
  const a = decode(payload) as unknown[];
  const type = a[0] as number;
  switch (type) {
    case 1:
      return {
        type,
        invocationId: (a[2] as string | null) ?? undefined,
        target: a[3] as string,
        arguments: a[4] as unknown[],
        streamIds: a[5] as string[] | undefined,
        raw: a,
      };
    case 2:
      return { type, invocationId: a[2] as string, item: a[3], raw: a };
    case 3: {
      const kind = a[3] as number; // 1 error, 2 void, 3 result
      return {
        type,
        invocationId: a[2] as string,
        ...(kind === 1 ? { error: a[4] as string } : {}),
        ...(kind === 3 ? { result: a[4] } : {}),
        raw: a,
      };
    }
    case 7:
      return { type, error: (a[1] as string | null) ?? undefined, allowReconnect: a[2] as boolean | undefined, raw: a };
    case 8:
    case 9:
      return { type, sequenceId: a[1] as number, raw: a };
    default:
      return { type, raw: a };
  }
}

/** Hub messages as the client writes them, in either protocol. */
export const write = {
  json: {
    invocation: (invocationId: string | undefined, target: string, args: unknown[], streamIds?: string[]) =>
      jsonRecord({
        type: 1,
        ...(invocationId !== undefined ? { invocationId } : {}),
        target,
        arguments: args,
        ...(streamIds ? { streamIds } : {}),
      }),
    streamInvocation: (invocationId: string, target: string, args: unknown[]) =>
      jsonRecord({ type: 4, invocationId, target, arguments: args }),
    streamItem: (invocationId: string, item: unknown) => jsonRecord({ type: 2, invocationId, item }),
    completion: (invocationId: string, result?: unknown) =>
      jsonRecord(result === undefined ? { type: 3, invocationId } : { type: 3, invocationId, result }),
    cancel: (invocationId: string) => jsonRecord({ type: 5, invocationId }),
    ping: () => jsonRecord({ type: 6 }),
    close: () => jsonRecord({ type: 7 }),
  },
  msgpack: {
    invocation: (invocationId: string | null, target: string, args: unknown[]) =>
      msgpackMessage([1, {}, invocationId, target, args, []]),
    streamInvocation: (invocationId: string, target: string, args: unknown[]) =>
      msgpackMessage([4, {}, invocationId, target, args, []]),
    ping: () => msgpackMessage([6]),
  },
};
