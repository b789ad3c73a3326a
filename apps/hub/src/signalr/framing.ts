// Message framing for the two hub protocols: JSON records end with 0x1E, MessagePack messages
// carry a VarInt length prefix. Readers accept arbitrary chunking (a message split over several
// chunks, or several messages in one chunk) and enforce the maximum message size.
import { CloseEvents } from './close';
import { ProtocolError } from './errors';

export const RECORD_SEPARATOR = 0x1e;
const EMPTY = Buffer.alloc(0);

export function tooLarge(size: number, max: number): ProtocolError {
  return new ProtocolError(
    `Message of ${size} bytes exceeds the maximum message size of ${max} bytes (maximumReceiveMessageSize).`,
    CloseEvents.MessageTooLarge,
  );
}

/** Splits a byte stream into 0x1E-terminated records (the separator is not included). */
export class RecordReader {
  private pending: Buffer = EMPTY;

  constructor(private readonly maxSize: number) {}

  feed(chunk: Buffer, onRecord: (record: Buffer) => void): void {
    const data = this.pending.length === 0 ? chunk : Buffer.concat([this.pending, chunk]);
    this.pending = EMPTY;
    let start = 0;
    for (;;) {
      const end = data.indexOf(RECORD_SEPARATOR, start);
      if (end < 0) break;
      if (end - start > this.maxSize) throw tooLarge(end - start, this.maxSize);
      const record = data.subarray(start, end);
      start = end + 1;
      onRecord(record);
    }
    if (start < data.length) {
      const rest = data.length - start;
      if (rest > this.maxSize) throw tooLarge(rest, this.maxSize);
      this.pending = data.subarray(start);
    }
  }

  /** Bytes received after the last complete record. */
  get buffered(): number {
    return this.pending.length;
  }
}

/** Splits a byte stream into VarInt-length-prefixed messages (the prefix is not included). */
export class LengthPrefixedReader {
  private pending: Buffer = EMPTY;

  constructor(private readonly maxSize: number) {}

  feed(chunk: Buffer, onMessage: (message: Buffer) => void): void {
    const data = this.pending.length === 0 ? chunk : Buffer.concat([this.pending, chunk]);
    this.pending = EMPTY;
    let offset = 0;
    while (offset < data.length) {
      // VarInt: 7 bits per byte, least significant group first, at most 5 bytes (< 2 GB).
      let size = 0;
      let shift = 0;
      let pos = offset;
      let complete = false;
      while (pos < data.length) {
        const byte = data[pos++];
        size += (byte & 0x7f) * 2 ** shift;
        if ((byte & 0x80) === 0) {
          complete = true;
          break;
        }
        shift += 7;
        if (shift >= 35) throw new ProtocolError('Invalid message length prefix: more than 5 VarInt bytes.');
      }
      if (!complete) break; // the prefix itself is split; wait for more bytes
      if (size > this.maxSize) throw tooLarge(size, this.maxSize);
      if (data.length - pos < size) break;
      const message = data.subarray(pos, pos + size);
      offset = pos + size;
      onMessage(message);
    }
    if (offset < data.length) this.pending = data.subarray(offset);
  }

  get buffered(): number {
    return this.pending.length;
  }
}

/** Writes the VarInt length prefix of `size` into `target` at `offset`; returns the prefix length. */
export function writeVarInt(size: number, target: Buffer, offset: number): number {
  let n = 0;
  do {
    let part = size & 0x7f;
    size = Math.floor(size / 128);
    if (size > 0) part |= 0x80;
    target[offset + n++] = part;
  } while (size > 0);
  return n;
}

export function varIntLength(size: number): number {
  let n = 1;
  while (size >= 128) {
    size = Math.floor(size / 128);
    n++;
  }
  return n;
}

/** Prefixes a payload with its VarInt length, in one allocation. */
export function lengthPrefixed(payload: Uint8Array): Buffer {
  const prefix = varIntLength(payload.length);
  const out = Buffer.allocUnsafe(prefix + payload.length);
  writeVarInt(payload.length, out, 0);
  out.set(payload, prefix);
  return out;
}
