// WebSockets transport. JSON goes in text frames and MessagePack in binary frames; incoming frames
// of either type are accepted (some clients send JSON in binary frames). A write callback tells us
// when buffered bytes drain, so a slow socket stops taking data and its connection queues instead.
//
// Server frames are never masked and, with permessage-deflate off, a frame is a fixed header plus
// the payload: the framer builds the whole frame once per message, and each receiver's write is one
// socket write of shared bytes. ws keeps the handshake, reading, control frames and close.
import type { Socket } from 'node:net';
import WebSocket from 'ws';
import type { Clock } from '../clock';
import type { Framer } from '../outbound';
import type { Transport, TransportSink } from './transport';

/** Past this many bytes buffered in the socket, the connection keeps messages in its own queue. */
const HIGH_WATER_MARK = 256 * 1024;
/** How long a closing socket waits for the peer's close frame. */
const CLOSE_TIMEOUT_MS = 2000;
const TEXT = { binary: false };
const BINARY = { binary: true };

/** A complete, unmasked, final WebSocket frame (RFC 6455 section 5.2) around a payload. */
export const webSocketFramer: Framer = {
  key: ':ws',
  frame(payload: Buffer, binary: boolean): Buffer {
    const n = payload.length;
    const header = n < 126 ? 2 : n < 65536 ? 4 : 10;
    const out = Buffer.allocUnsafe(header + n);
    out[0] = binary ? 0x82 : 0x81;
    if (n < 126) {
      out[1] = n;
    } else if (n < 65536) {
      out[1] = 126;
      out.writeUInt16BE(n, 2);
    } else {
      out[1] = 127;
      out.writeUInt32BE(Math.floor(n / 2 ** 32), 2);
      out.writeUInt32BE(n >>> 0, 6);
    }
    payload.copy(out, header);
    return out;
  },
};

export class WebSocketTransport implements Transport {
  readonly name = 'WebSockets' as const;
  readonly formats = ['Text', 'Binary'] as const;
  readonly inherentKeepAlive = false;
  readonly batches = false;
  readonly framer: Framer | undefined;
  private blocked = false;
  private sink: TransportSink | undefined;

  /** The TCP socket under ws (not part of ws's typed API, hence optional). */
  private readonly socket_: Socket | undefined;

  constructor(
    private readonly ws: WebSocket,
    private readonly clock: Clock,
  ) {
    this.socket_ = (ws as unknown as { _socket?: Socket })._socket;
    // Without access to the socket, fall back to ws.send (it frames per call).
    this.framer = this.socket_ ? webSocketFramer : undefined;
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

  write(bytes: Buffer, binary: boolean): void {
    if (this.ws.readyState !== WebSocket.OPEN) return;
    // Cork the socket for the rest of this tick: every frame written meanwhile (a burst of
    // broadcasts) leaves in one writev instead of one system call per frame.
    if (!this.corked && this.socket_) {
      this.corked = true;
      this.socket_.cork();
      process.nextTick(this.uncork);
    }
    if (this.socket_) this.socket_.write(bytes, this.sent);
    else this.ws.send(bytes, binary ? BINARY : TEXT, this.sent);
  }

  private corked = false;
  private readonly uncork = (): void => {
    this.corked = false;
    this.socket_?.uncork();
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
