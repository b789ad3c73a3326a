// SignalRServer: maps hubs at paths on an express app and its HTTP server.
//
//   const server = new SignalRServer(app, httpServer);
//   const ctx = server.mapHub('/chat', new ChatHub(), { keepAliveIntervalMs: 10_000 });
//
// permessage-deflate is off: the frames we send are small (a few hundred bytes), where zlib costs
// more CPU on both ends than it saves in bytes, and a compressor per socket costs memory.
import type { IncomingMessage, Server as HttpServer, ServerResponse } from 'node:http';
import type { Duplex } from 'node:stream';
import { WebSocketServer } from 'ws';
import { systemClock, type Clock } from './clock';
import { HubEndpoint, type Logger } from './endpoint';
import type { Hub } from './hub';
import { HttpEndpoint, rejectUpgrade } from './http';
import { resolveOptions, type HubOptionsExtra } from './options';
import { jsonProtocol } from './protocols/json';
import { messagePackProtocol } from './protocols/messagepack';
import type { HubProtocolCodec } from './protocols/protocol';
import type { HubContext, HubDefinition, HubOptions } from './types';
import type { Backplane } from './backplane/types';

/** The part of an express app the server uses. */
export interface MiddlewareHost {
  use(path: string, handler: (req: IncomingMessage, res: ServerResponse, next: (err?: unknown) => void) => void): unknown;
}

export interface SignalRServerOptions {
  logger?: Logger;
  /** The clock of every hub mapped here that names none in its own options (default systemClock). */
  clock?: Clock;
  /**
   * The backplane of every hub mapped here that names none in its own options (HubOptions.backplane):
   * sends, groups and client results then reach the hubs mapped at the same paths on other processes.
   * Default: none (everything stays in this process). See backplane/README.md.
   */
  backplane?: Backplane;
}

const defaultLogger: Logger = (level, message) => {
  if (level !== 'debug') console.error(`[signalr] ${level}: ${message}`);
};

interface Mapped {
  path: string;
  hub: HubEndpoint;
  http: HttpEndpoint;
  wss: WebSocketServer;
}

function normalise(path: string): string {
  if (!path.startsWith('/')) throw new TypeError(`Hub path must start with '/', got '${path}'.`);
  return path.length > 1 && path.endsWith('/') ? path.slice(0, -1) : path;
}

export class SignalRServer {
  private readonly mapped = new Map<string, Mapped>();
  private readonly logger: Logger;
  private readonly clock: Clock;
  private readonly backplane: Backplane | undefined;
  private readonly protocols: ReadonlyMap<string, HubProtocolCodec> = new Map([
    [jsonProtocol.name, jsonProtocol],
    [messagePackProtocol.name, messagePackProtocol],
  ]);
  private readonly onUpgrade = (req: IncomingMessage, socket: Duplex, head: Buffer) => this.upgrade(req, socket, head);

  constructor(
    private readonly app: MiddlewareHost,
    private readonly httpServer: HttpServer,
    options: SignalRServerOptions = {},
  ) {
    this.logger = options.logger ?? defaultLogger;
    this.clock = options.clock ?? systemClock;
    this.backplane = options.backplane;
    httpServer.on('upgrade', this.onUpgrade);
  }

  mapHub(path: string, hub: Hub | HubDefinition, options?: HubOptions & HubOptionsExtra): HubContext {
    const p = normalise(path);
    if (this.mapped.has(p)) throw new Error(`A hub is already mapped at '${p}'.`);
    const resolved = resolveOptions(options, this.clock, this.backplane);
    const endpoint = new HubEndpoint(p, hub, resolved, this.protocols, this.logger);
    const wss = new WebSocketServer({
      noServer: true,
      perMessageDeflate: false,
      clientTracking: false,
      // A frame may carry several messages; the per-message limit is enforced by the hub protocol reader.
      maxPayload: Math.max(1024 * 1024, resolved.maximumReceiveMessageSize * 4),
    });
    const http = new HttpEndpoint(endpoint, wss);
    this.mapped.set(p, { path: p, hub: endpoint, http, wss });
    this.app.use(p, (req, res, next) => {
      const url = new URL(req.url ?? '/', 'http://localhost');
      const sub = url.pathname === '/' ? '' : url.pathname;
      if (sub !== '' && sub !== '/negotiate') {
        next();
        return;
      }
      void http.handle(req, res, sub, url.searchParams);
    });
    return endpoint;
  }

  /** The HubContext of a mapped hub. */
  hub(path: string): HubContext | undefined {
    return this.mapped.get(normalise(path))?.hub;
  }

  /** The endpoint of a mapped hub, for in-process connections (transports/memory.ts). */
  endpoint(path: string): HubEndpoint | undefined {
    return this.mapped.get(normalise(path))?.hub;
  }

  private upgrade(req: IncomingMessage, socket: Duplex, head: Buffer): void {
    const url = new URL(req.url ?? '/', 'http://localhost');
    const p = url.pathname.length > 1 && url.pathname.endsWith('/') ? url.pathname.slice(0, -1) : url.pathname;
    const m = this.mapped.get(p);
    if (!m) {
      // Leave the socket to other upgrade listeners, if any.
      if (this.httpServer.listenerCount('upgrade') <= 1) rejectUpgrade(socket, 404, `No hub at '${p}'.`);
      return;
    }
    socket.on('error', () => undefined);
    void m.http.upgrade(req, socket, head, url.searchParams);
  }

  /** Closes every connection of every hub (each gets a Close message) and stops the timers. */
  async close(): Promise<void> {
    this.httpServer.off('upgrade', this.onUpgrade);
    for (const m of this.mapped.values()) {
      m.hub.shutdown();
      await new Promise<void>((resolve) => m.wss.close(() => resolve()));
    }
  }
}
