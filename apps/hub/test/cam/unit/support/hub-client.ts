// A small SignalR client over an in-process link (JSON hub protocol): handshake, invoke with a
// result, non-blocking send, client methods, clean close and abrupt drop. It knows nothing of the
// CAM hub. Nothing arrives until the network delivers it (MemoryNet.settle).
import type { HubMessage } from '../../../../src/signalr/messages';
import { jsonProtocol } from '../../../../src/signalr/protocols/json';
import type { MemoryLink } from '../../../../src/signalr/transports/memory';

const HANDSHAKE = Buffer.from(`${JSON.stringify({ protocol: 'json', version: 1 })}\x1e`);

/** One client method call the hub made on this client. */
export interface Received {
  readonly target: string;
  readonly args: unknown[];
}

interface PendingCall {
  resolve(value: unknown): void;
  reject(error: Error): void;
}

export class HubTestClient {
  /** Every client method call received, in order. */
  readonly received: Received[] = [];
  /** Set when the connection ended: the Close message's error, if any, and whether it was clean. */
  ended: { error?: string; clean: boolean } | undefined;
  private readonly reader = jsonProtocol.createReader(16 * 1024 * 1024);
  private readonly calls = new Map<string, PendingCall>();
  private readonly handlers = new Map<string, Set<(...args: unknown[]) => void>>();
  private nextId = 1;
  private handshake: { buffer: Buffer; resolve(): void; reject(error: Error): void } | undefined;
  private closeError: string | undefined;

  constructor(readonly link: MemoryLink) {
    link.bindClient({ data: (bytes) => this.data(bytes), ended: (clean) => this.finish(clean) });
  }

  get connectionId(): string {
    return this.link.connectionId;
  }

  /** Sends the handshake request; resolves when the hub's answer is delivered. */
  start(): Promise<void> {
    return new Promise((resolve, reject) => {
      this.handshake = { buffer: Buffer.alloc(0), resolve, reject };
      this.link.clientWrite(HANDSHAKE);
    });
  }

  /** Calls a hub method; resolves with its result, rejects with the hub's error text. */
  invoke(target: string, args: unknown[]): Promise<unknown> {
    const invocationId = String(this.nextId++);
    return new Promise((resolve, reject) => {
      if (this.ended) {
        reject(new Error(`invoke ${target}: the connection has ended`));
        return;
      }
      this.calls.set(invocationId, { resolve, reject });
      this.write({ type: 1, invocationId, target, arguments: args });
    });
  }

  /** Calls a hub method without waiting for (or getting) an answer. */
  send(target: string, args: unknown[]): void {
    this.write({ type: 1, target, arguments: args });
  }

  /** Handles a client method; returns the function that removes the handler. */
  on(target: string, handler: (...args: unknown[]) => void): () => void {
    let set = this.handlers.get(target);
    if (!set) this.handlers.set(target, (set = new Set()));
    set.add(handler);
    return () => set.delete(handler);
  }

  /** Arguments of every call of one client method received so far. */
  argsOf(target: string): unknown[][] {
    return this.received.filter((r) => r.target === target).map((r) => r.args);
  }

  /** A clean stop, as the official clients do it: a Close message, then the socket closes. */
  close(): void {
    if (this.link.ended) return;
    this.write({ type: 7 });
    this.link.clientClose();
    this.finish(true);
  }

  /** The socket is cut without a Close (a killed tab, a network loss). */
  drop(): void {
    this.link.drop();
    this.finish(false);
  }

  private write(message: HubMessage): void {
    this.link.clientWrite(jsonProtocol.write(message));
  }

  private data(bytes: Buffer): void {
    const hs = this.handshake;
    if (hs) {
      const buffer = Buffer.concat([hs.buffer, bytes]);
      const end = buffer.indexOf(0x1e);
      if (end < 0) {
        hs.buffer = buffer;
        return;
      }
      this.handshake = undefined;
      const answer = JSON.parse(buffer.subarray(0, end).toString('utf8')) as { error?: string };
      if (answer.error) hs.reject(new Error(`handshake refused: ${answer.error}`));
      else hs.resolve();
      const rest = buffer.subarray(end + 1);
      if (rest.length === 0) return;
      bytes = rest;
    }
    this.reader.feed(bytes, (m) => this.message(m));
  }

  private message(m: HubMessage): void {
    switch (m.type) {
      case 1: {
        this.received.push({ target: m.target, args: m.arguments });
        for (const handler of this.handlers.get(m.target) ?? []) handler(...m.arguments);
        // A client result nobody here provides: answer so the hub does not wait for it.
        if (m.invocationId !== undefined) {
          this.write({ type: 3, invocationId: m.invocationId, hasResult: false, error: `no client result for '${m.target}'` });
        }
        return;
      }
      case 3: {
        const call = this.calls.get(m.invocationId);
        if (!call) return;
        this.calls.delete(m.invocationId);
        if (m.error !== undefined) call.reject(new Error(m.error));
        else call.resolve(m.result);
        return;
      }
      case 7:
        this.closeError = m.error;
        return;
      default:
        return;
    }
  }

  private finish(clean: boolean): void {
    if (this.ended) return;
    this.ended = this.closeError !== undefined ? { clean, error: this.closeError } : { clean };
    const why = new Error(`the connection ended${this.closeError ? `: ${this.closeError}` : ''}`);
    this.handshake?.reject(why);
    this.handshake = undefined;
    for (const call of this.calls.values()) call.reject(why);
    this.calls.clear();
  }
}
