// One SignalR connection on the server: handshake, inbound parsing, the ordered bounded outbound
// queue, keep-alive bookkeeping, stateful reconnect (sequence ids, Ack, replay) and shutdown.
// Hub method dispatch lives in invocations.ts; sockets and HTTP in transports/.
import { HANDSHAKE_OK, handshakeError, parseHandshake } from './handshake';
import { MessageType, isSequenced, type HubMessage } from './messages';
import { ProtocolError } from './errors';
import type { ResolvedHubOptions } from './options';
import { Outbound, OutboundQueue, ReplayBuffer, framingKey, wireLength, type Wire } from './outbound';
import type { HubProtocolCodec, MessageReader } from './protocols/protocol';
import type { Transport, TransportName, TransportSink } from './transports/transport';
import type { HubCallerContext, QueueEvent } from './types';
import type { Invocations } from './invocations';
import type { Clock } from './clock';
import { CloseEvents, closeReason, type CloseReason } from './close';

export type ConnectionState = 'negotiated' | 'handshake' | 'connected' | 'reconnecting' | 'closed';

/** What a connection needs from the hub endpoint that owns it. */
export interface ConnectionHost {
  readonly options: ResolvedHubOptions;
  readonly protocols: ReadonlyMap<string, HubProtocolCodec>;
  /** Called once the handshake succeeded; returns the dispatcher for the connection's messages. */
  connected(conn: ServerConnection): Invocations;
  /**
   * Called once when a connected connection ends. `error` is set when the reason carries a message
   * (undefined for a clean end without one).
   */
  disconnected(conn: ServerConnection, error: Error | undefined, reason: CloseReason): void;
  /** Called when any connection ends (also one that never completed its handshake). */
  forget(conn: ServerConnection): void;
  /** Called when a negotiated connection attaches its first transport. */
  settled?(conn: ServerConnection): void;
  /**
   * Called once the handshake is valid, before it is answered: a promise delays the answer (and
   * everything after it) until it settles, so that a started client is reachable (a backplane
   * subscribes the connection's channel). Undefined answers at once.
   */
  reachable?(conn: ServerConnection): Promise<void> | undefined;
  log(level: 'debug' | 'warn' | 'error', message: string): void;
}

const PING = new Outbound({ type: MessageType.Ping }, '\u0000ping');
const KEY_ACK = '\u0000ack';
/** Under stateful reconnect, received messages are acknowledged this long after the first unacknowledged one. */
export const ACK_INTERVAL_MS = 1000;

export class ServerConnection implements TransportSink {
  state: ConnectionState = 'negotiated';
  transport: Transport | undefined;
  protocol: HubProtocolCodec | undefined;
  readonly items = new Map<string, unknown>();
  /** True once stateful reconnect is in force (asked in negotiate, handshake version 2, WebSockets). */
  stateful = false;
  readonly createdAt: number;
  lastReceived: number;
  lastSent: number;
  transportOpenedAt = 0;
  /** When the transport went away (stateful reconnect grace). */
  lostAt = 0;
  /** Remote address while it counts as a pending negotiate (endpoint bookkeeping). */
  pendingAddress: string | undefined;
  /** Why the connection ended; set once it is closed. */
  closeReason: CloseReason | undefined;

  private readonly clock: Clock;
  private readonly queue: OutboundQueue;
  private replay: ReplayBuffer | undefined;
  private reader: MessageReader | undefined;
  private handshakeBuf: Buffer | undefined;
  /** Set while a valid handshake waits for host.reachable: the bytes that came after it. */
  private afterHandshake: Buffer[] | undefined;
  private invocations: Invocations | undefined;
  /** Messages that arrived while the hub's onConnected was still running. */
  private held: HubMessage[] | undefined;
  private drainScheduled = false;
  /** Cache key of this connection's protocol and framing in Outbound (fixed after the handshake). */
  private framingKey: string | undefined;
  private draining = false;
  /** Set while the invocation queue is full: the transport is not read (inbound backpressure). */
  private inboundPaused = false;
  private writableWaiters: (() => void)[] = [];
  // Client-to-server sequencing (stateful reconnect).
  private recvNext = 1;
  private recvLatest = 0;
  ackDueAt = 0;
  /** Reused QueueEvents (frozen), built on first use: reporting allocates nothing per message. */
  private coalescedEvent: QueueEvent | undefined;
  private hookFailed = false;

  constructor(
    readonly connectionId: string,
    /** The secret id used on transports (equal to connectionId under negotiate version 0). */
    readonly token: string,
    private readonly host: ConnectionHost,
    readonly user: unknown,
    readonly statefulRequested: boolean,
  ) {
    this.clock = host.options.clock;
    this.createdAt = this.lastReceived = this.lastSent = this.clock.now();
    const max = host.options.maxQueuedMessages;
    this.queue = new OutboundQueue(max, max * 8, host.options.maxQueuedBytes);
    const self = this;
    this.context = {
      connectionId,
      user,
      items: this.items,
      get protocol() {
        return self.protocol?.name ?? '';
      },
      get transport() {
        return self.transport?.name ?? '';
      },
      abort: (error?: string) => this.close(closeReason(CloseEvents.Aborted, error)),
    };
  }

  get transportName(): TransportName | undefined {
    return this.transport?.name;
  }

  /** What hub methods see of this connection. */
  readonly context: HubCallerContext;

  /** Bytes POSTed before any transport was attached. */
  private early: Buffer[] | undefined;
  private earlyBytes = 0;

  /** Keeps bytes that arrived before the transport; false when they pass `limit`. */
  receiveEarly(chunk: Buffer, limit: number): boolean {
    if (this.earlyBytes + chunk.length > limit) return false;
    (this.early ??= []).push(chunk);
    this.earlyBytes += chunk.length;
    return true;
  }

  /** Attaches the first transport; the handshake follows. */
  attach(transport: Transport): void {
    this.transport = transport;
    this.state = 'handshake';
    this.host.settled?.(this);
    this.transportOpenedAt = this.clock.now();
    this.lastReceived = this.clock.now();
    const early = this.early;
    this.early = undefined;
    if (early) for (const chunk of early) this.receive(chunk);
  }

  /** Attaches a new WebSocket to a stateful connection and replays what the client has not acknowledged. */
  reattach(transport: Transport): void {
    const old = this.transport;
    this.transport = transport;
    if (old && old !== transport) old.terminate();
    if (this.inboundPaused) transport.pauseReading?.();
    const replay = this.replay!;
    const binary = this.protocol!.transferFormat === 'Binary';
    if (!replay.canReplay()) {
      // The client drops everything until a Sequence arrives; announce one it accepts (it has at
      // least everything it acknowledged) so that it reads the Close that follows.
      this.state = 'connected';
      this.writeRaw(this.protocol!.write({ type: MessageType.Sequence, sequenceId: replay.acknowledged + 1 }), binary);
      this.close(
        closeReason(
          CloseEvents.ReconnectBufferExceeded,
          `Stateful reconnect failed: unacknowledged messages exceeded the replay buffer of ${this.host.options.statefulReconnectBufferSize} bytes (statefulReconnectBufferSize).`,
        ),
      );
      return;
    }
    this.state = 'connected';
    this.lastReceived = this.clock.now();
    // Replayed bytes were framed for the same kind of transport (stateful reconnect is WebSockets only).
    this.writeRaw(this.protocol!.write({ type: MessageType.Sequence, sequenceId: replay.firstSequenceId() }), binary);
    for (const e of replay.pending()) transport.write(e.bytes, binary);
    this.lastSent = this.clock.now();
    transport.flush();
    this.drain();
  }

  // ---- inbound ----

  /**
   * Stops reading from the client while its invocations queue up (invocations.ts), so a client that
   * pipelines faster than its calls run waits in its own socket rather than growing the server's
   * memory with decoded messages, and sees that through its socket's buffered amount.
   */
  pauseInbound(): void {
    if (this.inboundPaused || this.state === 'closed') return;
    this.inboundPaused = true;
    this.transport?.pauseReading?.();
  }

  /** Whether the connection stopped reading from its client (diagnostics and tests). */
  get readingPaused(): boolean {
    return this.inboundPaused;
  }

  resumeInbound(): void {
    if (!this.inboundPaused) return;
    this.inboundPaused = false;
    // The client was not silent: the server was not reading.
    this.lastReceived = this.clock.now();
    this.transport?.resumeReading?.();
  }

  receive(chunk: Buffer): void {
    if (this.state === 'closed') return;
    this.lastReceived = this.clock.now();
    if (this.state === 'handshake') {
      if (this.afterHandshake) this.afterHandshake.push(chunk);
      else this.receiveHandshake(chunk);
      return;
    }
    if (!this.reader) return;
    try {
      this.reader.feed(chunk, this.onMessage);
    } catch (e) {
      if (e instanceof ProtocolError) {
        this.close(closeReason(e.event, e.message));
      } else {
        this.host.log('error', `Connection ${this.connectionId}: ${(e as Error).stack ?? String(e)}`);
        this.close(closeReason(CloseEvents.ServerError, 'Internal server error while processing a message.'));
      }
    }
  }

  private receiveHandshake(chunk: Buffer): void {
    const data = this.handshakeBuf ? Buffer.concat([this.handshakeBuf, chunk]) : chunk;
    const t = this.transport!;
    const result = parseHandshake(data, this.host.protocols, t.formats, this.host.options.maximumReceiveMessageSize);
    if (result.kind === 'incomplete') {
      this.handshakeBuf = data;
      return;
    }
    this.handshakeBuf = undefined;
    if (result.kind === 'error') {
      this.writeRaw(handshakeError(result.error), false);
      this.close(closeReason(CloseEvents.HandshakeFailed, result.error), { sendClose: false });
      return;
    }
    const wait = this.host.reachable?.(this);
    if (wait) {
      // Bytes after the handshake wait with it; the handshake timeout still applies.
      this.afterHandshake = result.rest.length > 0 ? [result.rest] : [];
      const go = () => {
        const rest = this.afterHandshake!;
        this.afterHandshake = undefined;
        if (this.state !== 'handshake') return;
        this.completeHandshake(result.protocol, result.version, rest.length > 0 ? Buffer.concat(rest) : Buffer.alloc(0));
      };
      wait.then(go, go);
      return;
    }
    this.completeHandshake(result.protocol, result.version, result.rest);
  }

  private completeHandshake(protocol: HubProtocolCodec, version: number, rest: Buffer): void {
    const t = this.transport!;
    this.protocol = protocol;
    this.reader = protocol.createReader(this.host.options.maximumReceiveMessageSize);
    this.stateful = this.statefulRequested && version >= 2 && t.name === 'WebSockets';
    if (this.stateful) this.replay = new ReplayBuffer(this.host.options.statefulReconnectBufferSize);
    this.writeRaw(HANDSHAKE_OK, protocol.transferFormat === 'Binary');
    this.state = 'connected';
    this.held = [];
    this.invocations = this.host.connected(this);
    if (rest.length > 0) this.receive(rest);
  }

  /** Called by the endpoint when the hub's onConnected finished; releases held messages. */
  ready(): void {
    const held = this.held;
    this.held = undefined;
    if (held) for (const m of held) this.dispatch(m);
  }

  private readonly onMessage = (m: HubMessage): void => {
    if (this.stateful && isSequenced(m)) {
      const id = this.recvNext++;
      if (id <= this.recvLatest) return; // a duplicate the client resent after reconnecting
      this.recvLatest = id;
      if (this.ackDueAt === 0) this.ackDueAt = this.clock.now() + ACK_INTERVAL_MS;
    }
    if (this.held) {
      // Control messages are handled at once; invocations wait for onConnected.
      if (isSequenced(m)) {
        if (this.held.length >= this.host.options.maxQueuedMessages) {
          throw new ProtocolError(
            `More than ${this.host.options.maxQueuedMessages} messages arrived before the hub finished onConnected (maxQueuedMessages).`,
            CloseEvents.InboundOverflow,
          );
        }
        this.held.push(m);
        return;
      }
    }
    this.dispatch(m);
  };

  private dispatch(m: HubMessage): void {
    switch (m.type) {
      case MessageType.Ping:
        return;
      case MessageType.Close:
        this.close(closeReason(CloseEvents.ClientClosed, m.error), { sendClose: false });
        return;
      case MessageType.Ack:
        this.replay?.ack(m.sequenceId);
        return;
      case MessageType.Sequence:
        if (!this.stateful) return;
        if (m.sequenceId > this.recvNext) {
          throw new ProtocolError(
            `Invalid Sequence message: sequenceId ${m.sequenceId} is greater than the next expected id ${this.recvNext}.`,
          );
        }
        this.recvNext = m.sequenceId;
        return;
      default:
        if (this.state === 'closed') return;
        this.invocations!.handle(m);
    }
  }

  // ---- outbound ----

  /** Queues a message; never waits. Overflow closes the connection with an error naming the limit. */
  enqueue(out: Outbound): void {
    if (this.state === 'closed') {
      out.settle(false);
      return;
    }
    const result = this.queue.push(out, this.sizeOf(out));
    if (result === 'coalesced') {
      // Acks replace acks too; only the app's messages are reported.
      if (this.host.options.onQueueEvent && out.coalesceKey !== KEY_ACK) {
        this.report((this.coalescedEvent ??= Object.freeze({ connectionId: this.connectionId, kind: 'coalesced' })));
      }
    } else if (result === 'overflow' || result === 'overflow-bytes') {
      out.settle(false);
      const max = this.host.options.maxQueuedMessages;
      this.close(
        closeReason(
          CloseEvents.QueueOverflow,
          result === 'overflow-bytes'
            ? `Outbound queue limit exceeded: more than ${this.host.options.maxQueuedBytes} bytes waiting for a slow connection (maxQueuedBytes).`
            : out.coalesceKey === undefined
            ? `Outbound queue limit exceeded: more than ${max} messages waiting for a slow connection (maxQueuedMessages).`
            : `Outbound queue limit exceeded: more than ${max * 8} distinct coalesce keys waiting (8 x maxQueuedMessages).`,
        ),
      );
      if (result === 'overflow-bytes') this.host.options.onLimitRefused?.('maxQueuedBytes');
      // Reported after the close: a hook that sends to this connection finds it closed, so once only.
      if (this.host.options.onQueueEvent) this.report(Object.freeze({ connectionId: this.connectionId, kind: 'overflow' }));
      return;
    }
    const t = this.transport;
    if (t && !t.batches) {
      // Straight to the socket while it keeps up; the queue only holds what a slow socket cannot take.
      this.drain();
    } else if (!this.drainScheduled) {
      this.drainScheduled = true;
      queueMicrotask(this.scheduledDrain);
    }
  }

  /**
   * The bytes a message will take on this connection's socket. Serializing here rather than at drain
   * costs nothing extra (the bytes are cached on the message, per framing, for every receiver); a
   * message that cannot be serialized counts 0 and is dropped, logged, at drain.
   */
  private sizeOf(out: Outbound): number {
    const protocol = this.protocol;
    if (!protocol || !this.transport) return 0;
    const framer = this.transport.framer;
    try {
      return wireLength(out.wire(protocol, framer, this.framingKey ?? (this.framingKey = framingKey(protocol, framer))));
    } catch {
      return 0;
    }
  }

  private report(event: QueueEvent): void {
    try {
      this.host.options.onQueueEvent!(event);
    } catch (e) {
      // Once per connection: a broken hook on a slow receiver would otherwise log every send.
      if (this.hookFailed) return;
      this.hookFailed = true;
      this.host.log('warn', `onQueueEvent failed (further failures on connection ${this.connectionId} are not logged): ${e instanceof Error ? e.message : String(e)}`);
    }
  }

  /** Resolves once the queue has room (for producers that can wait, like server streams). */
  whenWritable(): Promise<void> | undefined {
    if (this.state === 'closed' || this.queue.plain < this.host.options.maxQueuedMessages / 2) return undefined;
    return new Promise((resolve) => this.writableWaiters.push(resolve));
  }

  get queued(): number {
    return this.queue.length;
  }

  private readonly scheduledDrain = (): void => {
    this.drainScheduled = false;
    this.drain();
  };

  writable(): void {
    this.drain();
  }

  drain(): void {
    const t = this.transport;
    if (!t || this.draining || this.state !== 'connected') return;
    const protocol = this.protocol!;
    const binary = protocol.transferFormat === 'Binary';
    const framer = t.framer;
    const key = this.framingKey ?? (this.framingKey = framingKey(protocol, framer));
    this.draining = true;
    let wrote = false;
    try {
      while (this.queue.length > 0 && t.canWrite()) {
        const out = this.queue.shift()!;
        let wire: Wire;
        try {
          wire = out.wire(protocol, framer, key);
        } catch (e) {
          this.host.log('warn', `Dropped a message that cannot be serialized as ${protocol.name}: ${(e as Error).message}`);
          out.settle(false);
          continue;
        }
        if (Buffer.isBuffer(wire)) {
          if (this.replay && out.sequenced) this.replay.push(wire);
          t.write(wire, binary);
        } else {
          // A shared result in two parts: joined only where a replay must keep it, or the transport cannot take parts.
          if (this.replay && out.sequenced) this.replay.push(Buffer.concat(wire));
          if (t.writeParts) t.writeParts(wire, binary);
          else t.write(Buffer.concat(wire), binary);
        }
        out.settle(true);
        wrote = true;
      }
      if (wrote) {
        this.lastSent = this.clock.now();
        t.flush();
      }
    } finally {
      this.draining = false;
    }
    if (this.writableWaiters.length > 0 && this.queue.plain < this.host.options.maxQueuedMessages / 2) {
      this.releaseWaiters();
    }
  }

  private releaseWaiters(): void {
    const waiters = this.writableWaiters;
    this.writableWaiters = [];
    for (const w of waiters) w();
  }

  /** Writes bytes outside the queue (handshake answer, Close). */
  private writeRaw(protocolBytes: Buffer, binary: boolean): void {
    const t = this.transport;
    if (!t) return;
    t.write(t.framer ? t.framer.frame(protocolBytes, binary) : protocolBytes, binary);
    t.flush();
    this.lastSent = this.clock.now();
  }

  /** Periodic duties, driven by the endpoint's timer. */
  tick(now: number): void {
    const o = this.host.options;
    switch (this.state) {
      case 'negotiated':
        if (now - this.createdAt > o.connectTimeoutMs) {
          this.close(closeReason(CloseEvents.ConnectTimeout, `No transport was opened within ${o.connectTimeoutMs} ms of negotiate (connectTimeoutMs).`), { sendClose: false });
        }
        return;
      case 'handshake':
        if (now - this.transportOpenedAt > o.handshakeTimeoutMs) {
          const error = `Handshake was not completed within ${o.handshakeTimeoutMs} ms (handshakeTimeoutMs).`;
          this.writeRaw(handshakeError(error), false);
          this.close(closeReason(CloseEvents.HandshakeTimeout, error), { sendClose: false });
        }
        return;
      case 'reconnecting':
        if (now - this.lostAt > o.disconnectGraceMs) {
          this.close(closeReason(CloseEvents.ReconnectExpired, `The client did not reconnect within ${o.disconnectGraceMs} ms (disconnectGraceMs).`), { sendClose: false });
        }
        return;
      case 'connected': {
        const t = this.transport!;
        if (t.inherentKeepAlive) {
          const idle = t.idleSince?.();
          if (idle !== undefined && now - idle > o.clientTimeoutMs) {
            this.close(closeReason(CloseEvents.ClientTimeout, `Long polling client stopped polling for ${o.clientTimeoutMs} ms (clientTimeoutMs).`), { sendClose: false });
          }
          return;
        }
        // While paused the server is not reading, so silence is not the client's.
        if (!this.inboundPaused && now - this.lastReceived > o.clientTimeoutMs) {
          this.close(closeReason(CloseEvents.ClientTimeout, `Client timeout: nothing received for ${o.clientTimeoutMs} ms (clientTimeoutMs).`));
          return;
        }
        if (this.ackDueAt !== 0 && now >= this.ackDueAt) {
          this.ackDueAt = 0;
          this.enqueue(new Outbound({ type: MessageType.Ack, sequenceId: this.recvLatest }, KEY_ACK));
        }
        if (now - this.lastSent >= o.keepAliveIntervalMs && this.queue.length === 0) this.enqueue(PING);
        return;
      }
      default:
        return;
    }
  }

  transportClosed(transport: Transport, clean: boolean): void {
    if (transport !== this.transport || this.state === 'closed') return;
    if (this.stateful && !clean && this.state === 'connected') {
      // Keep the connection (groups, streams, queued messages) while the client reconnects.
      this.state = 'reconnecting';
      this.lostAt = this.clock.now();
      return;
    }
    this.close(clean ? closeReason(CloseEvents.TransportClosed) : closeReason(CloseEvents.TransportLost, 'The transport closed unexpectedly.'), {
      sendClose: false,
    });
  }

  /**
   * Ends the connection for `reason`. Unless `sendClose` is false the client first gets a Close
   * message carrying the reason's message; `allowReconnect` tells clients with automatic reconnect
   * to come back (server shutdown). Idempotent: the first reason is the one kept.
   */
  close(reason: CloseReason, how: { sendClose?: boolean; allowReconnect?: boolean } = {}): void {
    if (this.state === 'closed') return;
    const wasConnected = this.state === 'connected' || this.state === 'reconnecting';
    const hadTransport = this.state !== 'negotiated' && this.state !== 'reconnecting';
    this.state = 'closed';
    this.closeReason = reason;
    this.queue.clear();
    const t = this.transport;
    if (t && hadTransport) {
      if (how.sendClose !== false && this.protocol) {
        try {
          this.writeRaw(
            this.protocol.write({ type: MessageType.Close, error: reason.message, allowReconnect: how.allowReconnect === true }),
            this.protocol.transferFormat === 'Binary',
          );
        } catch {
          // the socket is already gone
        }
      }
      t.close();
    } else if (t) {
      t.terminate();
    }
    this.releaseWaiters();
    const err = reason.message !== undefined ? new Error(reason.message) : undefined;
    this.invocations?.dispose(err ?? new Error('The connection was closed.'));
    if (wasConnected) this.host.disconnected(this, err, reason);
    this.host.forget(this);
  }
}
