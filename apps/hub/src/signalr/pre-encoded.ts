// Results encoded once and shared by many callers.
//
// A hub method that returns the same large value to many callers (a snapshot of the whole world)
// returns a `PreEncoded` of it: the value is encoded at most once per hub protocol, the first time a
// caller of that protocol needs it, and every caller's Completion is its own small head (type and
// invocation id differ per caller) spliced in front of those shared bytes. Only a Completion's result
// is spliced, and a PreEncoded inside a PreEncoded's value (a field of its object, an element of one of
// its arrays): each is encoded once per protocol however many values hold it. A PreEncoded anywhere
// else in a message is an error.
//
// `withReceipt(result, settled)` tells the hub method when its Completion left: `settled(true)` once its
// bytes were handed to the transport (written to the socket, or to the poll that carries them),
// `settled(false)` when it never will be (the connection closed first, or the result could not be
// encoded). The app uses it to bound what one connection has in flight.
import type { HubProtocolCodec } from './protocols/protocol';
import { nextTurn } from './clock';

const yieldTurn = (): Promise<void> => new Promise((resolve) => nextTurn(resolve));

export class PreEncoded {
  /** The value's bytes per protocol, as the chunks the encoder made (written in turn, never joined to send). */
  private readonly byProtocol = new Map<string, readonly Buffer[]>();
  private readonly joined = new Map<string, Buffer>();
  private readonly preparing = new Map<string, Promise<void>>();
  /** Protocol name -> who waits for its bytes (whenEncoded) before anyone started them. */
  private waiters: Map<string, () => void> | undefined;

  constructor(readonly value: unknown) {}

  /**
   * Resolves once the value's bytes in the protocol named `name` exist, or its encoding failed: the
   * layer queues a caller's Completion right after (an app may hold something until then).
   */
  whenEncoded(name: string): Promise<void> {
    if (this.byProtocol.has(name)) return Promise.resolve();
    const running = this.preparing.get(name);
    if (running) return running;
    return new Promise((resolve) => {
      const before = this.waiters?.get(name);
      (this.waiters ??= new Map()).set(name, before ? () => (before(), resolve()) : resolve);
    });
  }

  private encodedFor(name: string): void {
    const waiting = this.waiters?.get(name);
    if (!waiting) return;
    this.waiters!.delete(name);
    waiting();
  }

  /** True once the value's bytes in `protocol` exist. */
  has(protocol: HubProtocolCodec): boolean {
    return this.byProtocol.has(protocol.name);
  }

  /**
   * Encodes the value for `protocol` a slice at a time, yielding to the event loop between slices
   * (`encodeValueSliced`), once however many callers wait for it. The layer awaits this before it sends
   * a Completion carrying the value, so a large shared result never holds the loop for long. A failure
   * is left to `chunks()`, which the caller's Completion reports.
   */
  prepare(protocol: HubProtocolCodec): Promise<void> {
    if (this.byProtocol.has(protocol.name)) return Promise.resolve();
    let running = this.preparing.get(protocol.name);
    if (!running) {
      running = protocol
        .encodeValueSliced(this.value, yieldTurn)
        .then(
          (chunks) => {
            if (!this.byProtocol.has(protocol.name)) this.byProtocol.set(protocol.name, chunks);
          },
          () => undefined,
        )
        .finally(() => {
          this.preparing.delete(protocol.name);
          this.encodedFor(protocol.name);
        });
      this.preparing.set(protocol.name, running);
    }
    return running;
  }

  /** The value's bytes in `protocol`, in chunks; encoded at once on first use if not prepared. */
  chunks(protocol: HubProtocolCodec): readonly Buffer[] {
    let chunks = this.byProtocol.get(protocol.name);
    if (!chunks) {
      chunks = [protocol.encodeValue(this.value)];
      this.byProtocol.set(protocol.name, chunks);
      this.encodedFor(protocol.name);
    }
    return chunks;
  }

  /** The value's bytes in `protocol` as one buffer (JSON text, or one MessagePack value). */
  encoded(protocol: HubProtocolCodec): Buffer {
    let bytes = this.joined.get(protocol.name);
    if (!bytes) {
      const chunks = this.chunks(protocol);
      bytes = chunks.length === 1 ? chunks[0] : Buffer.concat(chunks);
      this.joined.set(protocol.name, bytes);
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
    for (const chunks of this.byProtocol.values()) for (const c of chunks) n += c.length;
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
