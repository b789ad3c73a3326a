// WebSockets transport. JSON goes in text frames and MessagePack in binary frames; incoming frames
// of either type are accepted (some clients send JSON in binary frames). A write callback tells us
// when buffered bytes drain, so a slow socket stops taking data and its connection queues instead.
//
// Framed once: server frames are never masked and, with permessage-deflate off, a frame is a fixed
// header plus the payload. The framer builds the whole frame once per message with ws's own
// `WebSocket.Sender.frame()`, and each receiver's write hands those shared bytes to its socket's
// sender (`sendFrame`), so a broadcast frames nothing per receiver. Both are feature-detected on ws;
// where either is missing (or the socket negotiated an extension) the transport falls back to
// `ws.send`, which frames per call. ws keeps the handshake, reading, control frames and close.
//
// Corked per tick: the first write of an event-loop turn corks the TCP socket the HTTP server handed
// to the upgrade, until the next tick, so a burst of messages (several broadcasts in one turn) leaves
// in one writev rather than one system call each. Writes still go through ws; only the socket's
// public cork/uncork is used, and only when the caller passes that socket.
import type { Duplex } from 'node:stream';
import WebSocket, * as wsModule from 'ws';
import type { Clock } from '../clock';
import type { Framer } from '../outbound';
import type { Transport, TransportSink } from './transport';

/** Past this many bytes buffered in the socket, the connection keeps messages in its own queue. */
const HIGH_WATER_MARK = 256 * 1024;
/** How long a closing socket waits for the peer's close frame. */
export const CLOSE_TIMEOUT_MS = 2000;
const TEXT = { binary: false };
const BINARY = { binary: true };

type WriteCallback = (error?: Error) => void;

/** What ws offers for pre-encoded frames (not in its typings, hence detected at run time). */
interface FrameBuilder {
  frame(data: Buffer, options: { fin: boolean; rsv1: boolean; opcode: number; mask: boolean; readOnly: boolean }): Buffer[];
}
interface FrameSender {
  sendFrame(list: Buffer[], cb?: WriteCallback): void;
}

function asBuilder(candidate: unknown): FrameBuilder | undefined {
  return typeof (candidate as Partial<FrameBuilder> | undefined)?.frame === 'function' ? (candidate as FrameBuilder) : undefined;
}
// ws's ES module exports Sender by name; its CommonJS entry hangs it on the WebSocket class.
const builder =
  asBuilder((wsModule as unknown as { Sender?: unknown }).Sender) ?? asBuilder((WebSocket as unknown as { Sender?: unknown }).Sender);

const TEXT_FRAME = { fin: true, rsv1: false, opcode: 0x1, mask: false, readOnly: false };
const BINARY_FRAME = { fin: true, rsv1: false, opcode: 0x2, mask: false, readOnly: false };

/**
 * A complete, unmasked, final, uncompressed WebSocket frame around a payload, built by ws. One
 * buffer (header and payload together), so that every receiver's write is one socket write.
 */
export const webSocketFramer: Framer | undefined = builder && {
  key: ':ws',
  frame(payload: Buffer, binary: boolean): Buffer {
    const list = builder.frame(payload, binary ? BINARY_FRAME : TEXT_FRAME);
    return list.length === 1 ? list[0] : Buffer.concat(list);
  },
  // ws sizes the header from the payload's length alone (unmasked frames never touch the payload).
  frameHeader(payloadLength: number, binary: boolean): Buffer {
    return builder.frame({ length: payloadLength } as Buffer, binary ? BINARY_FRAME : TEXT_FRAME)[0];
  },
};

/** The socket's sender, when pre-encoded frames can go through it; undefined means use ws.send. */
function frameSender(ws: WebSocket): FrameSender | undefined {
  if (!webSocketFramer) return undefined;
  // A negotiated extension (permessage-deflate) would need every frame compressed by ws itself.
  if (ws.extensions !== '') return undefined;
  const sender = (ws as unknown as { _sender?: Partial<FrameSender> | null })._sender;
  return typeof sender?.sendFrame === 'function' ? (sender as FrameSender) : undefined;
}

export interface WebSocketTransportOptions {
  /** false forces `ws.send` (the fallback), even where pre-encoded frames would work. Default true. */
  preEncoded?: boolean;
  /** The upgraded socket under `ws` (from the 'upgrade' event), corked per tick while writing. */
  socket?: Duplex;
}

export class WebSocketTransport implements Transport {
  readonly name = 'WebSockets' as const;
  readonly formats = ['Text', 'Binary'] as const;
  readonly inherentKeepAlive = false;
  readonly batches = false;
  /** Set when writes take pre-encoded frames; undefined when they take protocol bytes for ws.send. */
  readonly framer: Framer | undefined;
  private readonly sender: FrameSender | undefined;
  private readonly tcp: Duplex | undefined;
  private corked = false;
  private blocked = false;
  private sink: TransportSink | undefined;

  constructor(
    private readonly ws: WebSocket,
    private readonly clock: Clock,
    options: WebSocketTransportOptions = {},
  ) {
    this.sender = options.preEncoded === false ? undefined : frameSender(ws);
    this.framer = this.sender ? webSocketFramer : undefined;
    this.tcp = options.socket;
  }

  /** Starts delivering socket events to the connection. */
  bind(sink: TransportSink): void {
    this.sink = sink;
    this.ws.on('message', (data: Buffer | ArrayBuffer | Buffer[]) => {
      sink.receive(Array.isArray(data) ? Buffer.concat(data) : Buffer.isBuffer(data) ? data : Buffer.from(data));
    });
    this.ws.on('close', (code: number) => {
      // 1006: the socket dropped without a close frame; a stateful client will come back.
      sink.transportClosed(this, code !== 1006);
    });
    this.ws.on('error', () => {
      // 'close' follows; nothing to add.
    });
  }

  canWrite(): boolean {
    if (this.ws.readyState !== WebSocket.OPEN) return false;
    if (this.ws.bufferedAmount < HIGH_WATER_MARK) return true;
    this.blocked = true;
    return false;
  }

  /** `bytes` is a whole frame when `framer` is set, else the protocol bytes. */
  write(bytes: Buffer, binary: boolean): void {
    if (this.ws.readyState !== WebSocket.OPEN) return;
    if (this.tcp && !this.corked) {
      this.corked = true;
      this.tcp.cork();
      process.nextTick(this.uncork);
    }
    if (this.sender) this.sender.sendFrame([bytes], this.sent);
    else this.ws.send(bytes, binary ? BINARY : TEXT, this.sent);
  }

  /** A frame in parts (header and head, then shared chunks): one write each through ws's sender, corked. */
  writeParts(parts: readonly Buffer[], binary: boolean): void {
    if (!this.sender) {
      this.write(Buffer.concat(parts), binary);
      return;
    }
    if (this.ws.readyState !== WebSocket.OPEN) return;
    if (this.tcp && !this.corked) {
      this.corked = true;
      this.tcp.cork();
      process.nextTick(this.uncork);
    }
    // sendFrame with one buffer is one socket write; the last carries the drain callback.
    const last = parts.length - 1;
    for (let i = 0; i < last; i++) this.sender.sendFrame([parts[i]]);
    this.sender.sendFrame([parts[last]], this.sent);
  }

  private readonly uncork = (): void => {
    this.corked = false;
    this.tcp!.uncork();
  };

  private readonly sent = (): void => {
    if (this.blocked && this.ws.bufferedAmount < HIGH_WATER_MARK) {
      this.blocked = false;
      this.sink?.writable();
    }
  };

  flush(): void {}

  close(): void {
    if (this.ws.readyState !== WebSocket.OPEN && this.ws.readyState !== WebSocket.CONNECTING) return;
    this.ws.close(1000);
    // A peer that never answers the close frame must not hold the socket (or a shutdown) for long.
    this.clock.setTimeout(() => this.ws.terminate(), CLOSE_TIMEOUT_MS);
  }

  pauseReading(): void {
    if (this.ws.readyState === WebSocket.OPEN) this.ws.pause();
  }

  resumeReading(): void {
    if (this.ws.readyState === WebSocket.OPEN) this.ws.resume();
  }

  terminate(): void {
    this.ws.removeAllListeners('close');
    this.ws.removeAllListeners('message');
    this.ws.on('error', () => undefined);
    this.ws.terminate();
  }

  /** For tests and diagnostics: drops the socket as a network failure would. */
  get socket(): WebSocket {
    return this.ws;
  }
}
