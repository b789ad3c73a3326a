// A SignalR peer over a bare WebSocket: negotiate with fetch, handshake and messages framed by hand.
// Every wait is bounded and, when it fails, says what it waited for and what did arrive.
import type { Socket } from 'node:net';
import WebSocket from 'ws';
import { fromJson, fromMsgpack, jsonRecord, splitLengthPrefixed, splitRecords, write, type WireMessage } from './wire';

export type HubProtocolName = 'json' | 'messagepack';
export const DEFAULT_WAIT_MS = 5_000;

export interface NegotiateReply {
  status: number;
  contentType: string | null;
  body: Record<string, unknown>;
  text: string;
}

export async function negotiate(baseUrl: string, path = '/diag', query = 'negotiateVersion=1', method = 'POST'): Promise<NegotiateReply> {
  const res = await fetch(`${baseUrl}${path}/negotiate${query ? `?${query}` : ''}`, {
    method,
    signal: AbortSignal.timeout(DEFAULT_WAIT_MS),
  });
  const text = await res.text();
  let body: Record<string, unknown> = {};
  try {
    body = JSON.parse(text) as Record<string, unknown>;
  } catch {
    // not JSON: left empty, the text is kept for the assertion message
  }
  return { status: res.status, contentType: res.headers.get('content-type'), body, text };
}

/** The id to put in the WebSocket URL: connectionToken for negotiate v1, the connection id for v0. */
export async function negotiateToken(baseUrl: string, path = '/diag'): Promise<{ connectionId: string; token: string }> {
  const r = await negotiate(baseUrl, path);
  if (r.status !== 200) throw new Error(`negotiate answered ${r.status}: ${r.text}`);
  return { connectionId: String(r.body.connectionId), token: String(r.body.connectionToken) };
}

export function wsUrl(baseUrl: string, path: string, id?: string): string {
  const u = new URL(path, baseUrl.replace(/^http/, 'ws'));
  if (id !== undefined) u.searchParams.set('id', id);
  return u.toString();
}

/** What a refused WebSocket upgrade answered. */
export async function refusedUpgrade(url: string): Promise<{ status: number; body: string }> {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(url);
    const timer = setTimeout(() => {
      ws.terminate();
      reject(new Error(`no answer to the upgrade of ${url} within ${DEFAULT_WAIT_MS} ms`));
    }, DEFAULT_WAIT_MS);
    ws.on('open', () => {
      clearTimeout(timer);
      ws.terminate();
      reject(new Error(`the upgrade of ${url} was accepted; expected a refusal`));
    });
    ws.on('unexpected-response', (_req, res) => {
      let body = '';
      res.setEncoding('utf8');
      res.on('data', (c: string) => (body += c));
      res.on('end', () => {
        clearTimeout(timer);
        resolve({ status: res.statusCode ?? 0, body });
      });
      res.on('error', () => {
        clearTimeout(timer);
        resolve({ status: res.statusCode ?? 0, body });
      });
    });
    ws.on('error', (e) => {
      clearTimeout(timer);
      reject(e);
    });
  });
}

export interface OpenOptions {
  path?: string;
  /** The id query parameter; omitted means "negotiate first", null means none at all (skip negotiation). */
  id?: string | null;
  /** Subprotocol headers etc. are not needed: SignalR puts everything in the URL. */
  headers?: Record<string, string>;
}

export interface CloseInfo {
  code: number;
  reason: string;
}

/** A raw WebSocket to a hub, with a decoder for whatever the server sends. */
export class RawClient {
  readonly received: WireMessage[] = [];
  /** Records received before the handshake answer was parsed (always JSON). */
  handshakeAnswer?: Record<string, unknown>;
  protocol: HubProtocolName = 'json';
  readonly closed: Promise<CloseInfo>;
  /** Frames as they arrived: whether each was binary. */
  readonly frameKinds: boolean[] = [];
  private buffered: Buffer = Buffer.alloc(0);
  private waiters: Array<() => void> = [];
  private nextId = 1;
  private decodeError?: Error;

  private constructor(readonly ws: WebSocket, readonly socket: Socket) {
    this.closed = new Promise((resolve) => {
      ws.on('close', (code, reason) => {
        resolve({ code, reason: reason.toString('utf8') });
        this.wake();
      });
    });
    ws.on('message', (data, isBinary) => {
      this.frameKinds.push(isBinary);
      const chunk = Array.isArray(data) ? Buffer.concat(data) : Buffer.from(data as ArrayBuffer);
      this.onData(chunk);
    });
    ws.on('error', () => {
      // a reset shows up as 'close' too; errors are asserted through close codes
    });
  }

  static async open(baseUrl: string, options: OpenOptions = {}): Promise<RawClient> {
    const path = options.path ?? '/diag';
    let id: string | undefined;
    if (options.id === undefined) id = (await negotiateToken(baseUrl, path)).token;
    else if (options.id !== null) id = options.id;
    const url = wsUrl(baseUrl, path, id);
    return new Promise((resolve, reject) => {
      const ws = new WebSocket(url, { headers: options.headers });
      let socket: Socket | undefined;
      const timer = setTimeout(() => {
        ws.terminate();
        reject(new Error(`WebSocket ${url} did not open within ${DEFAULT_WAIT_MS} ms`));
      }, DEFAULT_WAIT_MS);
      ws.on('upgrade', (res) => (socket = res.socket as Socket));
      ws.once('open', () => {
        clearTimeout(timer);
        resolve(new RawClient(ws, socket!));
      });
      ws.once('unexpected-response', (_req, res) => {
        clearTimeout(timer);
        reject(new Error(`WebSocket ${url} refused with HTTP ${res.statusCode}`));
      });
      ws.once('error', (e) => {
        clearTimeout(timer);
        reject(e);
      });
    });
  }

  /** Opens, handshakes and waits for the empty handshake answer. */
  static async connect(
    baseUrl: string,
    protocol: HubProtocolName = 'json',
    options: OpenOptions & { binaryHandshake?: boolean; version?: number } = {},
  ): Promise<RawClient> {
    const c = await RawClient.open(baseUrl, options);
    c.protocol = protocol;
    c.send(jsonRecord({ protocol, version: options.version ?? 1 }), options.binaryHandshake ?? false);
    const answer = await c.handshake();
    if (answer.error !== undefined) throw new Error(`handshake refused: ${String(answer.error)}`);
    return c;
  }

  send(data: string | Buffer, binary = typeof data !== 'string'): void {
    this.ws.send(data, { binary });
  }

  /** Waits for the handshake answer (the first JSON record the server sends). */
  async handshake(timeoutMs = DEFAULT_WAIT_MS): Promise<Record<string, unknown>> {
    await this.until(() => this.handshakeAnswer !== undefined, timeoutMs, 'the handshake answer');
    return this.handshakeAnswer!;
  }

  /** Removes and returns the first received message that matches. */
  async next(match: (m: WireMessage) => boolean = () => true, timeoutMs = DEFAULT_WAIT_MS, what = 'a message'): Promise<WireMessage> {
    let found: WireMessage | undefined;
    await this.until(
      () => {
        const i = this.received.findIndex((m) => m.type !== 6 && match(m));
        if (i < 0) return false;
        found = this.received.splice(i, 1)[0];
        return true;
      },
      timeoutMs,
      what,
    );
    return found!;
  }

  /** Like next, but pings count too. */
  async nextIncludingPings(match: (m: WireMessage) => boolean, timeoutMs: number, what: string): Promise<WireMessage> {
    let found: WireMessage | undefined;
    await this.until(
      () => {
        const i = this.received.findIndex(match);
        if (i < 0) return false;
        found = this.received.splice(i, 1)[0];
        return true;
      },
      timeoutMs,
      what,
    );
    return found!;
  }

  newId(): string {
    return String(this.nextId++);
  }

  /** Sends an invocation in this client's protocol and waits for its Completion. */
  async invoke(target: string, args: unknown[], timeoutMs = DEFAULT_WAIT_MS): Promise<WireMessage> {
    const id = this.newId();
    this.send(this.protocol === 'json' ? write.json.invocation(id, target, args) : write.msgpack.invocation(id, target, args));
    return this.next((m) => m.type === 3 && m.invocationId === id, timeoutMs, `the Completion of ${target} (id ${id})`);
  }

  /** A Close message, then the WebSocket close; both bounded. */
  async expectClose(timeoutMs = DEFAULT_WAIT_MS): Promise<{ close: WireMessage; socket: CloseInfo }> {
    const close = await this.next((m) => m.type === 7, timeoutMs, 'a Close message');
    const socket = await this.socketClosed(timeoutMs);
    return { close, socket };
  }

  async socketClosed(timeoutMs = DEFAULT_WAIT_MS): Promise<CloseInfo> {
    let timer: NodeJS.Timeout | undefined;
    const timeout = new Promise<never>((_, reject) => {
      timer = setTimeout(() => reject(new Error(`the server did not close the WebSocket within ${timeoutMs} ms`)), timeoutMs);
    });
    try {
      return await Promise.race([this.closed, timeout]);
    } finally {
      clearTimeout(timer);
    }
  }

  /** Resolves once the server has read everything sent so far (it answered a WebSocket ping). */
  async flush(timeoutMs = DEFAULT_WAIT_MS): Promise<void> {
    await new Promise<void>((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`no pong within ${timeoutMs} ms`)), timeoutMs);
      this.ws.once('pong', () => {
        clearTimeout(timer);
        resolve();
      });
      this.ws.ping();
    });
  }

  get isOpen(): boolean {
    return this.ws.readyState === WebSocket.OPEN;
  }

  async close(): Promise<void> {
    if (this.ws.readyState === WebSocket.CLOSED) return;
    this.ws.close();
    await this.socketClosed().catch(() => this.ws.terminate());
  }

  private onData(chunk: Buffer): void {
    try {
      this.buffered = this.buffered.length ? Buffer.concat([this.buffered, chunk]) : chunk;
      if (this.handshakeAnswer === undefined) {
        const end = this.buffered.indexOf(0x1e);
        if (end < 0) return;
        this.handshakeAnswer = JSON.parse(this.buffered.subarray(0, end).toString('utf8')) as Record<string, unknown>;
        this.buffered = this.buffered.subarray(end + 1);
      }
      if (this.protocol === 'json') {
        const { records, rest } = splitRecords(this.buffered);
        for (const r of records) this.received.push(fromJson(r));
        this.buffered = rest;
      } else {
        const { payloads, rest } = splitLengthPrefixed(this.buffered);
        for (const p of payloads) this.received.push(fromMsgpack(p));
        this.buffered = rest;
      }
    } catch (e) {
      this.decodeError = new Error(`could not decode what the server sent: ${(e as Error).message}`);
    }
    this.wake();
  }

  private wake(): void {
    const waiters = this.waiters;
    this.waiters = [];
    for (const w of waiters) w();
  }

  private until(done: () => boolean, timeoutMs: number, what: string): Promise<void> {
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => {
        reject(new Error(`waited ${timeoutMs} ms for ${what}; received so far: ${this.describeReceived()}`));
      }, timeoutMs);
      const check = (): void => {
        if (this.decodeError) {
          clearTimeout(timer);
          reject(this.decodeError);
        } else if (done()) {
          clearTimeout(timer);
          resolve();
        } else if (this.ws.readyState === WebSocket.CLOSED) {
          clearTimeout(timer);
          reject(new Error(`the socket closed while waiting for ${what}; received: ${this.describeReceived()}`));
        } else {
          this.waiters.push(check);
        }
      };
      check();
    });
  }

  private describeReceived(): string {
    const parts = this.received.map((m) => JSON.stringify(m.raw)).slice(-10);
    return parts.length ? parts.join(' ') : '(nothing)';
  }
}
