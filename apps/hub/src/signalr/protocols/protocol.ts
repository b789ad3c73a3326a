// A hub protocol turns bytes into HubMessages and back. One instance serves every connection;
// readers hold the per-connection framing state.
import type { HubMessage } from '../messages';
import { ProtocolError } from '../errors';

export type TransferFormat = 'Text' | 'Binary';

export interface MessageReader {
  /** Parses every complete message in `chunk` (plus bytes left from earlier chunks). Throws ProtocolError. */
  feed(chunk: Buffer, onMessage: (message: HubMessage) => void): void;
}

export interface HubProtocolCodec {
  readonly name: string;
  readonly transferFormat: TransferFormat;
  /** Highest hub protocol version spoken; handshakes asking for more are refused. */
  readonly maxVersion: number;
  createReader(maxMessageSize: number): MessageReader;
  /**
   * The framed bytes of one message (separator or length prefix included). A Completion whose result
   * is a `PreEncoded` gets that value's shared bytes spliced in (see pre-encoded.ts).
   */
  write(message: HubMessage): Buffer;
  /**
   * A Completion whose result is a `PreEncoded`, as parts that together are `write(message)`: the
   * caller's own head, then the chunks shared by every caller. Undefined for every other message.
   */
  writeSplit?(message: HubMessage): Buffer[] | undefined;
  /** One value on its own, as it would appear inside a message (what `PreEncoded` keeps). */
  encodeValue(value: unknown): Buffer;
  /**
   * The same bytes' meaning, encoded a slice at a time: the fields of a plain object one by one, and
   * the elements of a large array field SLICE_ELEMENTS at a time, awaiting `pause()` between slices,
   * so a large value never holds the event loop for long.
   */
  encodeValueSliced(value: unknown, pause: () => Promise<void>): Promise<Buffer[]>;
}

/** Elements of an array encoded between two pauses of encodeValueSliced. */
export const SLICE_ELEMENTS = 64;

/**
 * A value encoded in steps: the generator yields between slices and returns the value's bytes as
 * chunks, in order (never joined: a large value is written chunk by chunk). `runSlices` runs it at
 * once, `runSlicesPaced` with a pause at each yield.
 */
export type Slices = Generator<void, Buffer[], void>;

export function runSlices(slices: Slices): Buffer[] {
  for (;;) {
    const step = slices.next();
    if (step.done) return step.value;
  }
}

export async function runSlicesPaced(slices: Slices, pause: () => Promise<void>): Promise<Buffer[]> {
  for (;;) {
    const step = slices.next();
    if (step.done) return step.value;
    await pause();
  }
}

/** An object whose own fields are what JSON and MessagePack encode (no toJSON, no class). */
export function isPlainRecord(value: unknown): value is Record<string, unknown> {
  if (typeof value !== 'object' || value === null || Array.isArray(value)) return false;
  const proto = Object.getPrototypeOf(value);
  return (proto === Object.prototype || proto === null) && typeof (value as { toJSON?: unknown }).toJSON !== 'function';
}

// Field checks shared by the protocols; errors name the field and what was expected.
export function expectString(value: unknown, field: string, messageName: string): string {
  if (typeof value !== 'string') {
    throw new ProtocolError(`Invalid ${messageName} message: '${field}' must be a string, got ${describe(value)}.`);
  }
  return value;
}

export function expectOptionalString(value: unknown, field: string, messageName: string): string | undefined {
  if (value === undefined || value === null) return undefined;
  return expectString(value, field, messageName);
}

export function expectArray(value: unknown, field: string, messageName: string): unknown[] {
  if (!Array.isArray(value)) {
    throw new ProtocolError(`Invalid ${messageName} message: '${field}' must be an array, got ${describe(value)}.`);
  }
  return value;
}

export function expectStreamIds(value: unknown, messageName: string): string[] | undefined {
  if (value === undefined || value === null) return undefined;
  const ids = expectArray(value, 'streamIds', messageName);
  for (const id of ids) expectString(id, 'streamIds[]', messageName);
  return ids.length === 0 ? undefined : (ids as string[]);
}

export function expectInteger(value: unknown, field: string, messageName: string): number {
  if (typeof value !== 'number' || !Number.isInteger(value)) {
    throw new ProtocolError(`Invalid ${messageName} message: '${field}' must be an integer, got ${describe(value)}.`);
  }
  return value;
}

export function describe(value: unknown): string {
  if (value === null) return 'null';
  if (Array.isArray(value)) return 'an array';
  return typeof value;
}
