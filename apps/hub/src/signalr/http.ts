// HTTP side of a hub endpoint: CORS, negotiate, Server-Sent Events and long polling GETs, the POST
// send half, DELETE, and WebSocket upgrades. Status codes: 401 refused by authenticate, 404 unknown
// connection id, 409 transport mismatch / id already in use / second concurrent poll, 413 body too large,
// 403 an Origin that isOriginAllowed refuses, or another user at transport connect than at negotiate.
import type { IncomingMessage, ServerResponse } from 'node:http';
import type { Duplex } from 'node:stream';
import type { WebSocketServer } from 'ws';
import { CloseEvents, closeReason } from './close';
import type { ServerConnection } from './connection';
import type { HubEndpoint } from './endpoint';
import { LimitError } from './errors';
import { LongPollingTransport } from './transports/longpolling';
import { ServerSentEventsTransport } from './transports/sse';
import { WebSocketTransport } from './transports/websocket';

const ALLOWED_HEADERS = 'Authorization, X-Requested-With, X-SignalR-User-Agent, Content-Type, X-SignalR-Connection-Token';

const TRANSPORTS = [
  { transport: 'WebSockets', transferFormats: ['Text', 'Binary'] },
  { transport: 'ServerSentEvents', transferFormats: ['Text'] },
  { transport: 'LongPolling', transferFormats: ['Text', 'Binary'] },
];

function remote(req: IncomingMessage): { remoteAddress?: string } {
  const address = req.socket?.remoteAddress;
  return address ? { remoteAddress: address } : {};
}

class HttpFailure extends Error {
  constructor(
    readonly status: number,
    message: string,
    readonly headers: Record<string, string> = {},
  ) {
    super(message);
  }
}

function text(res: ServerResponse, status: number, body: string): void {
  res.statusCode = status;
  res.setHeader('Content-Type', 'text/plain; charset=utf-8');
  res.end(body);
}

/** CORS with credentials: an allowed Origin is echoed, never '*'; a refused one gets no grant. */
export function applyCors(req: IncomingMessage, res: ServerResponse, isOriginAllowed?: (origin: string, req: IncomingMessage) => boolean): void {
  const origin = req.headers.origin;
  if (!origin) return;
  if (isOriginAllowed && !isOriginAllowed(origin, req)) return;
  res.setHeader('Access-Control-Allow-Origin', origin);
  res.setHeader('Access-Control-Allow-Credentials', 'true');
  res.setHeader('Vary', 'Origin');
  if (req.method === 'OPTIONS') {
    const asked = req.headers['access-control-request-headers'];
    res.setHeader('Access-Control-Allow-Headers', asked ? `${ALLOWED_HEADERS}, ${asked}` : ALLOWED_HEADERS);
    res.setHeader('Access-Control-Allow-Methods', 'GET, POST, DELETE, OPTIONS');
    res.setHeader('Access-Control-Max-Age', '600');
  }
}

export function bearerToken(req: IncomingMessage, query: URLSearchParams): string | undefined {
  const h = req.headers.authorization;
  if (h) {
    const m = /^Bearer\s+(.+)$/i.exec(h.trim());
    if (m) return m[1];
  }
  return query.get('access_token') ?? undefined;
}

async function authenticate(endpoint: HubEndpoint, req: IncomingMessage, query: URLSearchParams): Promise<unknown> {
  const hook = endpoint.options.authenticate;
  if (!hook) return undefined;
  let user: unknown;
  try {
    user = await hook(bearerToken(req, query), req);
  } catch (e) {
    throw new HttpFailure(401, `Unauthorized: ${e instanceof Error ? e.message : String(e)}`);
  }
  if (user === false) throw new HttpFailure(401, 'Unauthorized: the access token was refused.');
  return user;
}

/** A request from a browser page on a refused origin (403). */
function checkOrigin(endpoint: HubEndpoint, req: IncomingMessage): void {
  const origin = req.headers.origin;
  const allowed = endpoint.options.isOriginAllowed;
  if (origin && allowed && !allowed(origin, req)) throw new HttpFailure(403, `Forbidden: origin '${origin}' is not allowed.`);
}

/** Every transport connect authenticates again, and must be the user that negotiated. */
async function authenticateTransport(endpoint: HubEndpoint, conn: ServerConnection, req: IncomingMessage, query: URLSearchParams): Promise<void> {
  if (!endpoint.options.authenticate) return;
  const now = await authenticate(endpoint, req, query);
  const same = endpoint.options.sameUser;
  if (same && !same(conn.user, now)) throw new HttpFailure(403, 'Forbidden: the transport presents another user than the one that negotiated this connection.');
}

function readBody(req: IncomingMessage, limit: number): Promise<Buffer> {
  return new Promise((resolve, reject) => {
    const chunks: Buffer[] = [];
    let size = 0;
    req.on('data', (c: Buffer) => {
      size += c.length;
      if (size > limit) {
        // Answer 413 and drop the socket once the answer is out (the rest of the body is not read).
        reject(new HttpFailure(413, `Request body exceeds ${limit} bytes.`, { Connection: 'close' }));
        req.removeAllListeners('data');
        req.pause();
        return;
      }
      chunks.push(c);
    });
    req.on('end', () => resolve(chunks.length === 1 ? chunks[0] : Buffer.concat(chunks)));
    req.on('error', reject);
  });
}

function postLimit(endpoint: HubEndpoint): number {
  return Math.max(1024 * 1024, endpoint.options.maximumReceiveMessageSize * 4);
}

export class HttpEndpoint {
  constructor(
    readonly endpoint: HubEndpoint,
    private readonly wss: WebSocketServer,
  ) {}

  /** Handles a request under the hub path; `sub` is the rest of the path ('' or '/negotiate'). */
  async handle(req: IncomingMessage, res: ServerResponse, sub: string, query: URLSearchParams): Promise<void> {
    applyCors(req, res, this.endpoint.options.isOriginAllowed);
    try {
      if (req.method === 'OPTIONS') {
        res.statusCode = 204;
        res.end();
        return;
      }
      checkOrigin(this.endpoint, req);
      if (sub === '/negotiate') {
        if (req.method !== 'POST') throw new HttpFailure(405, 'negotiate expects POST.', { Allow: 'POST, OPTIONS' });
        await this.negotiate(req, res, query);
        return;
      }
      if (sub !== '' && sub !== '/') throw new HttpFailure(404, 'Not found.');
      switch (req.method) {
        case 'GET':
          await this.get(req, res, query);
          return;
        case 'POST':
          await this.post(req, res, query);
          return;
        case 'DELETE':
          this.delete(res, query);
          return;
        default:
          throw new HttpFailure(405, `Method ${req.method} is not supported on a hub endpoint; use GET, POST or DELETE.`, {
            Allow: 'GET, POST, DELETE, OPTIONS',
          });
      }
    } catch (e) {
      if (res.headersSent) {
        res.destroy();
        return;
      }
      if (e instanceof LimitError) {
        text(res, e.status, e.message);
      } else if (e instanceof HttpFailure) {
        for (const [k, v] of Object.entries(e.headers)) res.setHeader(k, v);
        text(res, e.status, e.message);
        if (e.status === 413) res.once('finish', () => req.destroy());
      }
      else {
        this.endpoint.log('error', `HTTP ${req.method} ${req.url}: ${(e as Error).stack ?? String(e)}`);
        text(res, 500, 'Internal server error.');
      }
    }
  }

  private async negotiate(req: IncomingMessage, res: ServerResponse, query: URLSearchParams): Promise<void> {
    const raw = query.get('negotiateVersion');
    const asked = raw === null ? 0 : Number(raw);
    if (!Number.isInteger(asked) || asked < 0) {
      throw new HttpFailure(400, `negotiateVersion must be a non-negative integer, got '${raw}'.`);
    }
    const negotiateVersion = Math.min(asked, 1);
    const user = await authenticate(this.endpoint, req, query);
    // Drain any body the client sent; negotiate reads only the query.
    await readBody(req, 64 * 1024);
    const statefulRequested = query.get('useStatefulReconnect') === 'true';
    const conn = this.endpoint.create({ user, negotiateVersion, statefulRequested, pending: true, ...remote(req) });
    const body: Record<string, unknown> = { negotiateVersion, connectionId: conn.connectionId };
    if (negotiateVersion >= 1) body.connectionToken = conn.token;
    body.availableTransports = TRANSPORTS;
    if (statefulRequested) body.useStatefulReconnect = true;
    res.statusCode = 200;
    res.setHeader('Content-Type', 'application/json; charset=utf-8');
    res.setHeader('Cache-Control', 'no-cache');
    res.end(JSON.stringify(body));
  }

  private find(query: URLSearchParams): ServerConnection {
    const id = query.get('id');
    if (!id) throw new HttpFailure(400, "Missing the 'id' query parameter (the connection token from negotiate).");
    const conn = this.endpoint.byToken.get(id);
    if (!conn) throw new HttpFailure(404, `No connection with id '${id}'.`);
    return conn;
  }

  private async get(req: IncomingMessage, res: ServerResponse, query: URLSearchParams): Promise<void> {
    const conn = this.find(query);
    const wantsSse = (req.headers.accept ?? '').includes('text/event-stream');
    if (wantsSse) {
      if (conn.state !== 'negotiated') {
        throw new HttpFailure(409, 'This connection already has a transport; Server-Sent Events cannot attach to it.');
      }
      await authenticateTransport(this.endpoint, conn, req, query);
      if (conn.state !== 'negotiated') throw new HttpFailure(409, 'This connection already has a transport; Server-Sent Events cannot attach to it.');
      conn.attach(new ServerSentEventsTransport(res, conn));
      return;
    }
    const t = conn.transport;
    if (t instanceof LongPollingTransport) {
      t.handlePoll(req, res);
      return;
    }
    if (t || conn.state !== 'negotiated') {
      if (conn.state === 'closed') {
        res.statusCode = 204;
        res.end();
        return;
      }
      throw new HttpFailure(409, `This connection uses ${t?.name ?? 'another transport'}; a long poll cannot attach to it.`);
    }
    await authenticateTransport(this.endpoint, conn, req, query);
    if (conn.transport || conn.state !== 'negotiated') throw new HttpFailure(409, 'This connection already has a transport; a long poll cannot attach to it.');
    // The first poll only establishes the transport and returns at once, empty.
    const lp = new LongPollingTransport(conn, this.endpoint.options.longPollTimeoutMs, this.endpoint.options.clock);
    conn.attach(lp);
    res.statusCode = 200;
    res.setHeader('Cache-Control', 'no-cache');
    res.setHeader('Content-Length', '0');
    res.end();
  }

  private async post(req: IncomingMessage, res: ServerResponse, query: URLSearchParams): Promise<void> {
    const conn = this.find(query);
    const t = conn.transport;
    if (conn.state === 'closed') throw new HttpFailure(404, 'The connection has ended.');
    if (t && t.name === 'WebSockets') {
      throw new HttpFailure(409, 'This connection uses WebSockets; POST is for Server-Sent Events and long polling.');
    }
    const body = await readBody(req, postLimit(this.endpoint));
    if (!t) {
      // Some clients POST the handshake before their first poll (ASP.NET Core accepts it): keep
      // the bytes until a transport attaches.
      if (!conn.receiveEarly(body, postLimit(this.endpoint))) {
        throw new HttpFailure(413, `More than ${postLimit(this.endpoint)} bytes posted before a transport was opened.`);
      }
    } else if (body.length > 0) {
      conn.receive(body);
    }
    res.statusCode = 200;
    res.setHeader('Content-Length', '0');
    res.end();
  }

  private delete(res: ServerResponse, query: URLSearchParams): void {
    const conn = this.find(query);
    if (conn.transport?.name === 'WebSockets') {
      throw new HttpFailure(409, 'This connection uses WebSockets; close the socket instead.');
    }
    conn.close(closeReason(CloseEvents.ClientClosed), { sendClose: false });
    text(res, 202, '');
  }

  // ---- WebSockets ----

  async upgrade(req: IncomingMessage, socket: Duplex, head: Buffer, query: URLSearchParams): Promise<void> {
    try {
      checkOrigin(this.endpoint, req);
      const id = query.get('id');
      let conn: ServerConnection;
      let reconnect = false;
      if (id === null) {
        // skipNegotiation: the WebSocket is the whole connection; no connectionToken, no stateful reconnect.
        const user = await authenticate(this.endpoint, req, query);
        conn = this.endpoint.create({ user, negotiateVersion: 0, statefulRequested: false, ...remote(req) });
      } else {
        const found = this.endpoint.byToken.get(id);
        if (!found || found.state === 'closed') throw new HttpFailure(404, `No connection with id '${id}'.`);
        conn = found;
        if (conn.state === 'negotiated') {
          // first transport
        } else if (conn.stateful && (conn.state === 'reconnecting' || conn.state === 'connected')) {
          reconnect = true;
        } else {
          throw new HttpFailure(
            409,
            conn.transport && conn.transport.name !== 'WebSockets'
              ? `This connection uses ${conn.transport.name}; a WebSocket cannot attach to it.`
              : 'This connection id is already in use by a WebSocket.',
          );
        }
        await authenticateTransport(this.endpoint, conn, req, query);
      }
      this.wss.handleUpgrade(req, socket, head, (ws) => {
        // The socket speaks WebSocket from here on: failures end it, never with an HTTP answer.
        try {
          if (conn.state === 'closed') {
            ws.close(1000);
            return;
          }
          const transport = new WebSocketTransport(ws, this.endpoint.options.clock, { socket });
          transport.bind(conn);
          if (reconnect) conn.reattach(transport);
          else conn.attach(transport);
        } catch (e) {
          this.endpoint.log('error', `WebSocket attach failed: ${(e as Error).stack ?? String(e)}`);
          ws.terminate();
        }
      });
    } catch (e) {
      const status = e instanceof HttpFailure || e instanceof LimitError ? e.status : 500;
      const message = e instanceof Error ? e.message : String(e);
      rejectUpgrade(socket, status, message);
    }
  }
}

const REASONS: Record<number, string> = { 400: 'Bad Request', 401: 'Unauthorized', 403: 'Forbidden', 404: 'Not Found', 409: 'Conflict', 429: 'Too Many Requests', 500: 'Internal Server Error', 503: 'Service Unavailable' };

export function rejectUpgrade(socket: Duplex, status: number, message: string): void {
  const body = Buffer.from(message, 'utf8');
  socket.end(
    `HTTP/1.1 ${status} ${REASONS[status] ?? 'Error'}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: ${body.length}\r\nConnection: close\r\n\r\n` +
      message,
  );
}
