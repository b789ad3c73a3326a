// A lean SignalR JSON client on a bare WebSocket for load generation: it parses only the head of
// each record to match Completions to their calls, so a multi-megabyte snapshot costs the load
// generator a scan, not a parse, and it can stop reading its socket on purpose.
import type { Socket } from 'node:net';
import WebSocket from 'ws';

const RS = 0x1e;

export class LightClient {
  private buffered: Buffer = Buffer.alloc(0);
  private nextId = 1;
  private readonly waiting = new Map<string, { resolve: (r: { error?: string; result?: unknown; bytes: number }) => void; reject: (e: Error) => void }>();
  /** Records received (every kind), and their bytes. */
  records = 0;
  bytes = 0;
  closed = false;
  readonly socket: Socket;

  private constructor(private readonly ws: WebSocket, socket: Socket) {
    this.socket = socket;
    ws.on('message', (data: Buffer) => this.onData(data));
    ws.on('close', () => {
      this.closed = true;
      for (const w of this.waiting.values()) w.reject(new Error('the connection closed'));
      this.waiting.clear();
    });
    ws.on('error', () => undefined);
  }

  static async connect(baseUrl: string, path = '/hub', timeoutMs = 10_000): Promise<LightClient> {
    const res = await fetch(`${baseUrl}${path}/negotiate?negotiateVersion=1`, { method: 'POST', signal: AbortSignal.timeout(timeoutMs) });
    if (res.status !== 200) throw new Error(`negotiate answered ${res.status}`);
    const { connectionToken } = (await res.json()) as { connectionToken: string };
    const url = new URL(path, baseUrl.replace(/^http/, 'ws'));
    url.searchParams.set('id', connectionToken);
    const ws = new WebSocket(url, { perMessageDeflate: false });
    const socket = await new Promise<Socket>((resolve, reject) => {
      let s: Socket | undefined;
      const timer = setTimeout(() => reject(new Error(`no WebSocket within ${timeoutMs} ms`)), timeoutMs);
      ws.once('upgrade', (r) => (s = r.socket as Socket));
      ws.once('open', () => {
        clearTimeout(timer);
        resolve(s!);
      });
      ws.once('error', (e) => {
        clearTimeout(timer);
        reject(e);
      });
    });
    const client = new LightClient(ws, socket);
    const answered = new Promise<void>((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error('no handshake answer')), timeoutMs);
      client.onHandshake = () => {
        clearTimeout(timer);
        resolve();
      };
    });
    ws.send('{"protocol":"json","version":1}\x1e');
    await answered;
    return client;
  }

  private onHandshake?: () => void;

  /** Sends an invocation; resolves with its Completion (result parsed only for small answers). */
  invoke(target: string, args: unknown[] = []): Promise<{ error?: string; result?: unknown; bytes: number }> {
    const id = String(this.nextId++);
    const done = new Promise<{ error?: string; result?: unknown; bytes: number }>((resolve, reject) => this.waiting.set(id, { resolve, reject }));
    this.ws.send(`{"type":1,"invocationId":"${id}","target":${JSON.stringify(target)},"arguments":${JSON.stringify(args)}}\x1e`);
    return done;
  }

  /** A non-blocking send: no invocation id, no answer. */
  send(target: string, args: unknown[] = []): void {
    this.ws.send(`{"type":1,"target":${JSON.stringify(target)},"arguments":${JSON.stringify(args)}}\x1e`);
  }

  /** A Ping message: keeps the hub's client timeout satisfied while this connection sends nothing else. */
  ping(): void {
    this.ws.send('{"type":6}\x1e');
  }

  /** Calls waiting for their answer. */
  get inFlight(): number {
    return this.waiting.size;
  }

  /** Bytes queued in this process that the kernel has not taken yet. */
  get sendBuffered(): number {
    return this.ws.bufferedAmount;
  }

  /** Stop reading the socket (the hub's sends back up); resume to read again. */
  pauseReading(): void {
    this.socket.pause();
  }

  resumeReading(): void {
    this.socket.resume();
  }

  close(): void {
    this.ws.terminate();
  }

  private onData(chunk: Buffer): void {
    this.bytes += chunk.length;
    this.buffered = this.buffered.length ? Buffer.concat([this.buffered, chunk]) : chunk;
    let start = 0;
    for (;;) {
      const end = this.buffered.indexOf(RS, start);
      if (end < 0) break;
      this.onRecord(this.buffered.subarray(start, end));
      start = end + 1;
    }
    this.buffered = start === this.buffered.length ? Buffer.alloc(0) : this.buffered.subarray(start);
  }

  private onRecord(record: Buffer): void {
    this.records++;
    if (this.onHandshake) {
      const h = this.onHandshake;
      this.onHandshake = undefined;
      h();
      return;
    }
    const head = record.subarray(0, 160).toString('utf8');
    if (!/"type":3\b/.test(head)) return;
    const id = /"invocationId":"([^"]*)"/.exec(head)?.[1];
    if (id === undefined) return;
    const w = this.waiting.get(id);
    if (!w) return;
    this.waiting.delete(id);
    if (record.length > 64 * 1024) {
      w.resolve({ bytes: record.length, ...(/"error":/.test(head) ? { error: 'error' } : {}) });
      return;
    }
    const m = JSON.parse(record.toString('utf8')) as { error?: string; result?: unknown };
    w.resolve({ ...m, bytes: record.length });
  }
}
