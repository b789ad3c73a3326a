// Outbound messages and the bounded per-connection queue.
//
// An Outbound is created once per send, however many receivers it has, and caches its bytes per
// hub protocol and transport framing: a broadcast is serialized once per protocol, never once per
// receiver. The queue keeps per-connection order; coalescible messages replace their queued
// predecessor in place so a slow receiver gets the newest value instead of a backlog.
import type { HubMessage } from './messages';
import { isSequenced } from './messages';
import type { HubProtocolCodec } from './protocols/protocol';
import type { Settled } from './pre-encoded';

/**
 * Wraps protocol bytes in a transport's own framing (a WebSocket frame header, Server-Sent Events
 * data lines), so that the framed bytes too are built once per message, not once per receiver.
 */
export interface Framer {
  readonly key: string;
  frame(protocolBytes: Buffer, binary: boolean): Buffer;
  /** The framing in front of a payload of this many bytes, when the payload may follow in parts. */
  frameHeader?(payloadLength: number, binary: boolean): Buffer;
}

/** What goes on a transport for one message: one buffer, or a head and shared chunks written in turn. */
export type Wire = Buffer | readonly Buffer[];

export function wireLength(wire: Wire): number {
  if (Buffer.isBuffer(wire)) return wire.length;
  let n = 0;
  for (const part of wire) n += part.length;
  return n;
}

/** The cache key of a protocol plus framing (computed once per connection). */
export function framingKey(protocol: HubProtocolCodec, framer: Framer | undefined): string {
  return framer ? protocol.name + framer.key : protocol.name;
}

export class Outbound {
  readonly sequenced: boolean;
  // The first framing is kept in fields; further ones (a broadcast to mixed clients) in a map.
  private key0: string | undefined;
  private bytes0: Buffer | undefined;
  private more: Map<string, Buffer> | undefined;
  /** Told once whether the message reached its transport (see withReceipt); for one receiver only. */
  private onSettled: Settled | undefined;

  constructor(
    readonly message: HubMessage,
    readonly coalesceKey?: string,
    settled?: Settled,
  ) {
    this.sequenced = isSequenced(message);
    this.onSettled = settled;
  }

  /** Reports, once, that the message was handed to the transport (true) or dropped (false). */
  settle(sent: boolean): void {
    const settled = this.onSettled;
    if (!settled) return;
    this.onSettled = undefined;
    settled(sent);
  }

  /**
   * The message on a transport with `framer`. A Completion carrying a shared result (PreEncoded) on a
   * framer that frames split payloads is a small head (framing plus the caller's own Completion
   * prefix) and the shared chunks themselves: nothing of the shared result is copied per caller.
   */
  wire(protocol: HubProtocolCodec, framer: Framer | undefined, key = framingKey(protocol, framer)): Wire {
    if (this.split?.key === key) return this.split.wire;
    const parts = framer?.frameHeader && protocol.writeSplit?.(this.message);
    if (!parts) return this.bytes(protocol, framer, key);
    const binary = protocol.transferFormat === 'Binary';
    parts[0] = Buffer.concat([framer.frameHeader!(wireLength(parts), binary), parts[0]]);
    this.split = { key, wire: parts };
    return parts;
  }

  private split: { key: string; wire: readonly Buffer[] } | undefined;

  bytes(protocol: HubProtocolCodec, framer: Framer | undefined, key = framingKey(protocol, framer)): Buffer {
    if (this.key0 === key) return this.bytes0!;
    const cached = this.more?.get(key);
    if (cached) return cached;
    let out: Buffer;
    if (framer) {
      out = framer.frame(this.bytes(protocol, undefined, protocol.name), protocol.transferFormat === 'Binary');
    } else {
      out = protocol.write(this.message);
    }
    if (this.key0 === undefined) {
      this.key0 = key;
      this.bytes0 = out;
    } else {
      (this.more ??= new Map()).set(key, out);
    }
    return out;
  }
}

/**
 * `coalesced`: the message took the place of a queued one with the same key (which is never sent).
 * `overflow`: past the message or key bound; `overflow-bytes`: past the byte bound.
 */
export type EnqueueResult = 'ok' | 'coalesced' | 'overflow' | 'overflow-bytes';

/**
 * FIFO of Outbounds for one connection. At most `maxPlain` non-coalescible messages, `maxKeys`
 * distinct coalesce keys and `maxBytes` bytes (as `push` is told each message's size) may wait; beyond
 * that `push` reports overflow and the caller closes the connection (memory stays bounded). A message
 * is always taken into an empty queue, whatever its size.
 */
export class OutboundQueue {
  private items: (Outbound | undefined)[] = [];
  /** The size of each item, at the same index. */
  private sizes: number[] = [];
  /** Bytes of the queued messages. */
  bytes = 0;
  private head = 0;
  /** Absolute index of items[0], so coalesce positions survive compaction. */
  private base = 0;
  private readonly keyed = new Map<string, number>();
  /** Queued messages without a coalesce key. */
  plain = 0;

  constructor(
    readonly maxPlain: number,
    readonly maxKeys: number,
    readonly maxBytes: number = Infinity,
  ) {}

  get length(): number {
    return this.items.length - this.head;
  }

  push(out: Outbound, size = 0): EnqueueResult {
    const key = out.coalesceKey;
    if (key !== undefined) {
      const at = this.keyed.get(key);
      if (at !== undefined) {
        const i = at - this.base;
        const grown = this.bytes - this.sizes[i] + size;
        if (grown > this.maxBytes && this.length > 1) return 'overflow-bytes';
        this.items[i]?.settle(false);
        this.items[i] = out;
        this.sizes[i] = size;
        this.bytes = grown;
        return 'coalesced';
      }
      if (this.keyed.size >= this.maxKeys) return 'overflow';
      if (this.bytes + size > this.maxBytes && this.length > 0) return 'overflow-bytes';
      this.keyed.set(key, this.base + this.items.length);
    } else {
      if (this.plain >= this.maxPlain) return 'overflow';
      if (this.bytes + size > this.maxBytes && this.length > 0) return 'overflow-bytes';
      this.plain++;
    }
    this.items.push(out);
    this.sizes.push(size);
    this.bytes += size;
    return 'ok';
  }

  /** The next message, left in place. */
  peek(): Outbound | undefined {
    return this.head < this.items.length ? this.items[this.head] : undefined;
  }

  shift(): Outbound | undefined {
    if (this.head >= this.items.length) return undefined;
    const out = this.items[this.head]!;
    this.items[this.head] = undefined;
    this.bytes -= this.sizes[this.head];
    const key = out.coalesceKey;
    if (key !== undefined) {
      if (this.keyed.get(key) === this.base + this.head) this.keyed.delete(key);
    } else {
      this.plain--;
    }
    this.head++;
    if (this.head === this.items.length) {
      // Emptied: reuse the array (the common case for a socket that keeps up).
      this.base += this.head;
      this.items.length = 0;
      this.sizes.length = 0;
      this.head = 0;
    } else if (this.head >= 1024 && this.head * 2 >= this.items.length) {
      this.items = this.items.slice(this.head);
      this.sizes = this.sizes.slice(this.head);
      this.base += this.head;
      this.head = 0;
    }
    return out;
  }

  clear(): void {
    for (let i = this.head; i < this.items.length; i++) this.items[i]?.settle(false);
    this.base += this.items.length;
    this.items = [];
    this.sizes = [];
    this.bytes = 0;
    this.head = 0;
    this.keyed.clear();
    this.plain = 0;
  }
}

/** Bytes sent under stateful reconnect and not yet acknowledged, for replay on a new transport. */
export class ReplayBuffer {
  private entries: { seq: number; bytes: Buffer }[] = [];
  private size = 0;
  /** Sequence id of the last message sent (ids start at 1, as the clients count). */
  lastSent = 0;
  private acked = 0;
  /** Highest id dropped unacknowledged because the buffer was full. */
  private evicted = 0;

  constructor(private readonly limit: number) {}

  push(bytes: Buffer): void {
    const seq = ++this.lastSent;
    this.entries.push({ seq, bytes });
    this.size += bytes.length;
    // Evict the oldest rather than stalling the sender; a reconnect that would need an evicted
    // message fails loudly instead of losing it silently.
    while (this.size > this.limit && this.entries.length > 1) {
      const dropped = this.entries.shift()!;
      this.size -= dropped.bytes.length;
      this.evicted = dropped.seq;
    }
  }

  ack(sequenceId: number): void {
    if (sequenceId <= this.acked) return;
    this.acked = Math.min(sequenceId, this.lastSent);
    let n = 0;
    while (n < this.entries.length && this.entries[n].seq <= this.acked) {
      this.size -= this.entries[n].bytes.length;
      n++;
    }
    if (n > 0) this.entries.splice(0, n);
  }

  /** Highest id the client acknowledged. */
  get acknowledged(): number {
    return this.acked;
  }

  /** False when messages the client has not acknowledged were evicted. */
  canReplay(): boolean {
    return this.evicted <= this.acked;
  }

  /** The id the Sequence message announces: the first replayed message, or the next new one. */
  firstSequenceId(): number {
    return this.entries.length > 0 ? this.entries[0].seq : this.lastSent + 1;
  }

  pending(): readonly { seq: number; bytes: Buffer }[] {
    return this.entries;
  }

  get bytes(): number {
    return this.size;
  }
}
