// Unit-test harness for one hub endpoint with no sockets: a transport that records what the
// connection writes (JSON hub protocol, so the records are readable), a client side that feeds bytes
// in, and a ManualClock that moves only when the test says so.
import { ManualClock } from '../../src/signalr/clock';
import type { CloseReason } from '../../src/signalr/close';
import type { ServerConnection } from '../../src/signalr/connection';
import { HubEndpoint } from '../../src/signalr/endpoint';
import { resolveOptions, type HubOptionsExtra } from '../../src/signalr/options';
import { jsonProtocol } from '../../src/signalr/protocols/json';
import type { Transport, TransportName, TransportSink } from '../../src/signalr/transports/transport';
import type { HubDefinition, HubInvocationContext, HubOptions } from '../../src/signalr/types';
import { within } from './helpers';

/** One record the connection wrote, with the clock's time when it did. */
export interface Written {
  at: number;
  message: Record<string, unknown>;
}

/** Records every message written; the connection sees a socket that always keeps up. */
export class FakeTransport implements Transport {
  readonly formats = ['Text', 'Binary'] as const;
  readonly inherentKeepAlive = false;
  readonly batches = false;
  readonly framer = undefined;
  readonly written: Written[] = [];
  closed = false;
  terminated = false;
  /** While true the transport takes nothing (a slow socket): the connection queues instead. */
  blocked = false;
  private sink: TransportSink | undefined;
  private waiters: (() => void)[] = [];

  constructor(
    private readonly clock: ManualClock,
    readonly name: TransportName = 'WebSockets',
  ) {}

  bind(sink: TransportSink): this {
    this.sink = sink;
    return this;
  }

  canWrite(): boolean {
    return !this.closed && !this.terminated && !this.blocked;
  }

  write(bytes: Buffer): void {
    for (const record of bytes.toString('utf8').split('\x1e')) {
      if (record.length > 0) this.written.push({ at: this.clock.now(), message: JSON.parse(record) as Record<string, unknown> });
    }
    const waiters = this.waiters;
    this.waiters = [];
    for (const w of waiters) w();
  }

  flush(): void {}

  close(): void {
    this.closed = true;
  }

  terminate(): void {
    this.terminated = true;
  }

  /** Messages of one hub protocol type (handshake answers have none). */
  ofType(type: number): Written[] {
    return this.written.filter((w) => w.message.type === type);
  }

  /** Resolves with the first written message that matches, waiting (bounded) for it if needed. */
  async next(match: (m: Record<string, unknown>) => boolean, what: string, ms = 2000): Promise<Written> {
    const find = () => this.written.find((w) => match(w.message));
    let found = find();
    while (!found) {
      await within(new Promise<void>((resolve) => this.waiters.push(resolve)), ms, what);
      found = find();
    }
    return found;
  }

  /** The client side: bytes arriving on the transport. */
  receive(text: string): void {
    this.sink!.receive(Buffer.from(text, 'utf8'));
  }

  /** Sends one JSON hub message from the client. */
  send(message: Record<string, unknown>): void {
    this.receive(JSON.stringify(message) + '\x1e');
  }

  /** The socket ends: cleanly (a close frame) or dropped (a network failure). */
  end(clean: boolean): void {
    this.sink!.transportClosed(this, clean);
  }
}

export interface Disconnect {
  connectionId: string;
  error: Error | undefined;
  reason: CloseReason;
}

/** A hub endpoint on a ManualClock with the JSON protocol, and what its onDisconnected saw. */
export class Harness {
  readonly clock = new ManualClock(0);
  readonly endpoint: HubEndpoint;
  readonly disconnects: Disconnect[] = [];
  readonly logs: string[] = [];
  private disconnectWaiters: (() => void)[] = [];

  constructor(
    options: HubOptions & HubOptionsExtra = {},
    methods: HubDefinition['methods'] = {},
    onConnected?: HubDefinition['onConnected'],
  ) {
    const disconnects = this.disconnects;
    const self = this;
    const hub: HubDefinition = {
      methods: {
        Echo: (x: unknown) => x,
        ...methods,
      },
      onConnected,
      onDisconnected(this: HubInvocationContext, error: Error | undefined, reason: CloseReason) {
        disconnects.push({ connectionId: this.context.connectionId, error, reason });
        const waiters = self.disconnectWaiters;
        self.disconnectWaiters = [];
        for (const w of waiters) w();
      },
    };
    this.endpoint = new HubEndpoint(
      '/test',
      hub,
      resolveOptions({ ...options, clock: this.clock }),
      new Map([[jsonProtocol.name, jsonProtocol]]),
      (level, message) => this.logs.push(`${level}: ${message}`),
    );
  }

  /** A negotiated connection with a fake transport attached (no handshake yet). */
  open(o: { stateful?: boolean; transport?: TransportName } = {}): { conn: ServerConnection; t: FakeTransport } {
    const conn = this.endpoint.create({ user: undefined, negotiateVersion: 1, statefulRequested: o.stateful === true });
    const t = new FakeTransport(this.clock, o.transport).bind(conn);
    conn.attach(t);
    return { conn, t };
  }

  /** A connection past its handshake (version 2 when stateful), with onConnected done. */
  async connect(o: { stateful?: boolean } = {}): Promise<{ conn: ServerConnection; t: FakeTransport }> {
    const opened = this.open(o);
    opened.t.receive(JSON.stringify({ protocol: 'json', version: o.stateful ? 2 : 1 }) + '\x1e');
    await opened.t.next((m) => Object.keys(m).length === 0, 'the handshake answer');
    // onConnected (none here) runs in a microtask; an Echo round trip proves the connection serves.
    opened.t.send({ type: 1, invocationId: 'ready', target: 'Echo', arguments: [1] });
    await opened.t.next((m) => m.type === 3 && m.invocationId === 'ready', 'the first completion');
    return opened;
  }

  /** Resolves with the onDisconnected call of a connection (bounded). */
  async disconnected(connectionId: string, ms = 2000): Promise<Disconnect> {
    const find = () => this.disconnects.find((d) => d.connectionId === connectionId);
    let found = find();
    while (!found) {
      await within(new Promise<void>((resolve) => this.disconnectWaiters.push(resolve)), ms, `onDisconnected of ${connectionId}`);
      found = find();
    }
    return found;
  }

  get tickMs(): number {
    return this.endpoint.tickMs;
  }

  dispose(): void {
    this.endpoint.shutdown();
  }
}
