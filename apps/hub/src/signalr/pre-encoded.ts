// Results encoded once and shared by many callers.
//
// A hub method that returns the same large value to many callers (a snapshot of the whole world)
// returns a `PreEncoded` of it: the value is encoded at most once per hub protocol, the first time a
// caller of that protocol needs it, and every caller's Completion is its own small head (type and
// invocation id differ per caller) spliced in front of those shared bytes. Only a Completion's result
// is spliced; a PreEncoded anywhere else in a message is an error.
//
// `withReceipt(result, settled)` tells the hub method when its Completion left: `settled(true)` once its
// bytes were handed to the transport (written to the socket, or to the poll that carries them),
// `settled(false)` when it never will be (the connection closed first, or the result could not be
// encoded). The app uses it to bound what one connection has in flight.
import type { HubProtocolCodec } from './protocols/protocol';

export class PreEncoded {
  private readonly byProtocol = new Map<string, Buffer>();

  constructor(readonly value: unknown) {}

  /** The value's bytes in `protocol` (JSON text, or one MessagePack value), encoded on first use. */
  encoded(protocol: HubProtocolCodec): Buffer {
    let bytes = this.byProtocol.get(protocol.name);
    if (!bytes) {
      bytes = protocol.encodeValue(this.value);
      this.byProtocol.set(protocol.name, bytes);
    }
    return bytes;
  }

  /** How many protocols it was encoded for so far (each at most once). */
  get encodings(): number {
    return this.byProtocol.size;
  }

  /** Guards against a PreEncoded placed where it is not spliced (it would be sent as its fields). */
  toJSON(): never {
    throw new TypeError('A PreEncoded value can only be the result of a Completion');
  }

  /** Encoded bytes held, all protocols together. */
  get bytes(): number {
    let n = 0;
    for (const b of this.byProtocol.values()) n += b.length;
    return n;
  }
}

export type Settled = (sent: boolean) => void;

/** A hub method's result with a callback for when its Completion was sent (or dropped). */
export class ReceiptedResult {
  constructor(
    readonly result: unknown,
    readonly settled: Settled,
  ) {}
}

export function withReceipt(result: unknown, settled: Settled): ReceiptedResult {
  return new ReceiptedResult(result, settled);
}
