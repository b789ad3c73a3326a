// An in-process transport: one connection of a mapped hub with no socket and no HTTP. It goes
// through the same authenticate hook, handshake, hub protocol, queue and lifecycle hooks as a
// WebSocket, but nothing moves on its own: bytes wait in each direction until the caller delivers
// them, so a test decides the order of every message and when a connection ends.
import type { IncomingMessage } from 'node:http';
import type { ServerConnection } from '../connection';
import type { HubEndpoint } from '../endpoint';
import type { Framer } from '../outbound';
import type { Transport, TransportSink } from './transport';

/** What the in-process client presents instead of an HTTP request. */
export interface MemoryRequest {
  /** Query parameters, as a socket would send them in its URL (`access_token`, app parameters). */
  query?: Record<string, string>;
  /** Request headers (lower-case names), e.g. `authorization`. */
  headers?: Record<string, string>;
}

/** The client's end of a link: what the server wrote to it, and how the link ended. */
export interface MemoryClientSink {
  data(bytes: Buffer): void;
  /** The server closed (`clean`) or dropped the transport. */
  ended(clean: boolean): void;
}

type ToServer = { kind: 'data'; bytes: Buffer } | { kind: 'end'; clean: boolean };
type ToClient = { kind: 'data'; bytes: Buffer } | { kind: 'end'; clean: boolean };

/** The server's side of one in-process link (the connection writes here). */
export class MemoryTransport implements Transport {
  readonly name = 'Memory' as const;
  readonly formats = ['Text', 'Binary'] as const;
  readonly inherentKeepAlive = false;
  readonly batches = false;
  readonly framer: Framer | undefined = undefined;

  constructor(private readonly link: MemoryLink) {}

  canWrite(): boolean {
    return !this.link.blocked;
  }

  write(bytes: Buffer, _binary: boolean): void {
    this.link.fromServer({ kind: 'data', bytes });
  }

  flush(): void {}

  close(): void {
    this.link.fromServer({ kind: 'end', clean: true });
  }

  terminate(): void {
    this.link.fromServer({ kind: 'end', clean: false });
  }
}

/**
 * Both directions of one in-process connection. Bytes and ends queue until `deliverToServer()` or
 * `deliverToClient()`; `block()` makes the transport report a full socket, so the connection's own
 * bounded queue fills as it would for a slow receiver.
 */
export class MemoryLink {
  readonly transport: MemoryTransport;
  blocked = false;
  private toServer: ToServer[] = [];
  private toClient: ToClient[] = [];
  private serverEnded = false;
  private clientEnded = false;
  private client: MemoryClientSink | undefined;

  constructor(
    private readonly sink: TransportSink,
    /** The connection id the hub sees. */
    readonly connectionId: string,
  ) {
    this.transport = new MemoryTransport(this);
  }

  /** Where the client end gets the server's bytes (set once, by the client). */
  bindClient(client: MemoryClientSink): void {
    this.client = client;
  }

  /** Items waiting to reach the server / the client. */
  get pendingToServer(): number {
    return this.toServer.length;
  }

  get pendingToClient(): number {
    return this.toClient.length;
  }

  /** True once either end has ended the link (delivered or not). */
  get ended(): boolean {
    return this.serverEnded || this.clientEnded;
  }

  // ---- client end

  /** The client writes bytes (they reach the server on the next delivery). */
  clientWrite(bytes: Buffer): void {
    if (this.clientEnded) throw new Error('MemoryLink: the client end is closed');
    this.toServer.push({ kind: 'data', bytes });
  }

  /** The client closes the socket cleanly, after what it wrote (a WebSocket close frame). */
  clientClose(): void {
    if (this.clientEnded) return;
    this.clientEnded = true;
    this.toServer.push({ kind: 'end', clean: true });
  }

  /**
   * The link is cut (a network loss, a killed tab): what is in flight either way is lost, and the
   * server sees an abrupt end on the next delivery.
   */
  drop(): void {
    if (this.clientEnded) return;
    this.clientEnded = true;
    this.toServer = [{ kind: 'end', clean: false }];
    this.toClient = [];
  }

  // ---- delivery

  /** Delivers everything queued for the server, in order; returns how many items moved. */
  deliverToServer(): number {
    let moved = 0;
    while (this.toServer.length > 0) {
      const item = this.toServer.shift()!;
      moved++;
      if (item.kind === 'data') this.sink.receive(item.bytes);
      else this.sink.transportClosed(this.transport, item.clean);
    }
    return moved;
  }

  /** Delivers everything queued for the client, in order; returns how many items moved. */
  deliverToClient(): number {
    let moved = 0;
    while (this.toClient.length > 0) {
      const item = this.toClient.shift()!;
      moved++;
      if (item.kind === 'data') this.client?.data(item.bytes);
      else this.client?.ended(item.clean);
    }
    return moved;
  }

  /** Lets a blocked transport take data again (the connection drains its queue). */
  unblock(): void {
    if (!this.blocked) return;
    this.blocked = false;
    this.sink.writable();
  }

  block(): void {
    this.blocked = true;
  }

  /** Server side: called by the transport. */
  fromServer(item: ToClient): void {
    if (this.serverEnded) return;
    if (item.kind === 'end') {
      this.serverEnded = true;
      // An end the client caused needs no answer; an end the server caused is news to the client.
      if (this.clientEnded) return;
    } else if (this.clientEnded) {
      return; // nobody reads a cut link
    }
    this.toClient.push(item);
  }
}

/** A request-shaped object for the authenticate hook: only url and headers are meaningful. */
function requestOf(path: string, request: MemoryRequest): IncomingMessage {
  const query = new URLSearchParams(request.query ?? {}).toString();
  const fake = { method: 'GET', url: query ? `${path}?${query}` : path, headers: { ...request.headers } };
  return fake as unknown as IncomingMessage;
}

/**
 * Opens an in-process connection on a mapped hub's endpoint: runs its authenticate hook (token
 * from `authorization: Bearer` or `access_token`, as for a socket), creates the connection and
 * attaches the transport. The handshake and everything after it go over the returned link.
 */
export async function connectInMemory(endpoint: HubEndpoint, request: MemoryRequest = {}): Promise<MemoryLink> {
  let user: unknown;
  const hook = endpoint.options.authenticate;
  if (hook) {
    const auth = request.headers?.authorization;
    const bearer = auth ? /^Bearer\s+(.+)$/i.exec(auth.trim())?.[1] : undefined;
    const token = bearer ?? request.query?.access_token;
    try {
      user = await hook(token, requestOf(endpoint.path, request));
    } catch (e) {
      throw new Error(`Unauthorized: ${e instanceof Error ? e.message : String(e)}`);
    }
    if (user === false) throw new Error('Unauthorized: the access token was refused.');
  }
  const conn: ServerConnection = endpoint.create({ user, negotiateVersion: 1, statefulRequested: false });
  const link = new MemoryLink(conn, conn.connectionId);
  conn.attach(link.transport);
  return link;
}
