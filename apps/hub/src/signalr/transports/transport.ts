// What a connection needs from a transport. Transports know sockets and HTTP; connections know
// the hub protocol.
import type { Framer } from '../outbound';
import type { TransferFormat } from '../protocols/protocol';

/** 'Memory' is the in-process transport (transports/memory.ts): tests and same-process clients. */
export type TransportName = 'WebSockets' | 'ServerSentEvents' | 'LongPolling' | 'Memory';

export interface Transport {
  readonly name: TransportName;
  /** Transfer formats the transport can carry. */
  readonly formats: readonly TransferFormat[];
  /** Long polling keeps itself alive: no pings, no client timeout (its own idle check instead). */
  readonly inherentKeepAlive: boolean;
  /**
   * True when the transport gains from collecting messages before writing (long polling answers a
   * poll with a batch). Others write as soon as a message is queued.
   */
  readonly batches: boolean;
  /** Extra framing around protocol bytes, if the transport needs it. */
  readonly framer: Framer | undefined;
  /** True when the transport takes more data now without growing its own buffers past a high-water mark. */
  canWrite(): boolean;
  /** Writes framed bytes; `binary` selects the WebSocket frame type. */
  write(bytes: Buffer, binary: boolean): void;
  /**
   * Writes one frame given in parts (a small head, then shared chunks), without joining them;
   * offered where the framer can frame a split message (`Framer.frameHeader`).
   */
  writeParts?(parts: readonly Buffer[], binary: boolean): void;
  /** End of a batch of writes (long polling answers the held poll here). */
  flush(): void;
  /** Ends the transport after what was written. */
  close(): void;
  /** Long polling: when the last poll ended, or undefined while a poll is held. */
  idleSince?(): number | undefined;
  /** Drops the transport at once, without a clean close (used to replace a stale stateful socket). */
  terminate(): void;
  /**
   * Inbound backpressure: stop reading from the client until resumeReading(), so what it sends
   * waits in its own socket buffers rather than in the server's memory. Transports that cannot
   * (HTTP sends) leave these out.
   */
  pauseReading?(): void;
  resumeReading?(): void;
}

/** Callbacks a transport makes into its connection. */
export interface TransportSink {
  receive(chunk: Buffer): void;
  /** The transport can take data again after canWrite() returned false. */
  writable(): void;
  /** The transport ended. `clean` is false for a dropped socket (stateful reconnect may follow). */
  transportClosed(transport: Transport, clean: boolean): void;
}
