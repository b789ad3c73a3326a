// Hub method dispatch for one connection: invocations (with the parallel-invocation limit),
// server-to-client streams with cancellation, client-to-server stream arguments, and client results.
import { ClientStream } from './client-stream';
import { nextTurn, type Timer } from './clock';
import { CloseEvents, closeReason } from './close';
import type { ServerConnection } from './connection';
import type { ResolvedHub, ResolvedMethod } from './hub';
import {
  MessageType,
  type CompletionMessage,
  type HubMessage,
  type InvocationMessage,
  type StreamInvocationMessage,
} from './messages';
import type { ResolvedHubOptions } from './options';
import { Outbound } from './outbound';
import { PreEncoded, ReceiptedResult } from './pre-encoded';
import type { GroupManager, HubCallerClients, HubInvocationContext } from './types';

export interface InvocationEnv {
  readonly hub: ResolvedHub;
  readonly clients: HubCallerClients;
  readonly groups: GroupManager;
  readonly options: ResolvedHubOptions;
  log(level: 'debug' | 'warn' | 'error', message: string): void;
}

interface PendingResult {
  resolve(value: unknown): void;
  reject(error: Error): void;
  timer: Timer;
}

function isThenable(v: unknown): v is PromiseLike<unknown> {
  return typeof v === 'object' && v !== null && typeof (v as { then?: unknown }).then === 'function';
}

function isAsyncIterable(v: unknown): v is AsyncIterable<unknown> {
  return (
    typeof v === 'object' &&
    v !== null &&
    typeof (v as { [Symbol.asyncIterator]?: unknown })[Symbol.asyncIterator] === 'function'
  );
}

/** The client sees the thrown Error's message (like ASP.NET Core with detailed errors enabled). */
function errorText(e: unknown): string {
  if (e instanceof Error) return e.message;
  return typeof e === 'string' ? e : 'An unexpected error occurred on the server.';
}

/**
 * Inbound backpressure: past this many invocations waiting for a slot, the connection stops reading
 * from its client; it reads again once at most RESUME_AT wait. Small, because one message may be a
 * large batch: what waits has been decoded already and holds memory. Never while the server waits
 * for something only the client's next messages bring (a client result, items of a client stream):
 * those must stay readable, so such a connection queues up to maxQueuedMessages as before.
 */
export const PAUSE_AT = 4;
export const RESUME_AT = 1;

export class Invocations {
  /** The context of plain invocations and lifecycle hooks; its signal aborts when the connection ends. */
  readonly context: HubInvocationContext;
  private readonly connectionSignal = new AbortController();
  private running = 0;
  private waiting: (() => void)[] = [];
  private readonly serverStreams = new Map<string, AbortController>();
  private readonly clientStreams = new Map<string, ClientStream>();
  private readonly pending = new Map<string, PendingResult>();
  private nextResultId = 0;
  private disposed = false;

  constructor(
    private readonly conn: ServerConnection,
    private readonly env: InvocationEnv,
  ) {
    this.context = {
      context: conn.context,
      clients: env.clients,
      groups: env.groups,
      signal: this.connectionSignal.signal,
    };
  }

  /** Server-to-client streams still running (diagnostics and tests). */
  get activeStreams(): number {
    return this.serverStreams.size;
  }

  handle(m: HubMessage): void {
    switch (m.type) {
      case MessageType.Invocation:
        this.invocation(m);
        return;
      case MessageType.StreamInvocation:
        this.streamInvocation(m);
        return;
      case MessageType.StreamItem: {
        this.clientStreams.get(m.invocationId)?.push(m.item);
        return;
      }
      case MessageType.Completion:
        this.completion(m);
        return;
      case MessageType.CancelInvocation:
        this.serverStreams.get(m.invocationId)?.abort();
        return;
      default:
        return;
    }
  }

  // ---- client -> server invocations ----

  private invocation(m: InvocationMessage): void {
    const method = this.find(m);
    if (!method) return;
    const streams = this.openStreams(m.streamIds);
    const args = streams ? m.arguments.concat(streams) : m.arguments;
    if (!this.checkArity(method, args.length, m.invocationId, streams)) return;
    if (streams) {
      // Invocations with stream arguments run at once and take no slot: their items must keep flowing.
      void this.run(method, args, m.invocationId, streams);
      return;
    }
    const start = () => {
      this.running++;
      void this.run(method, args, m.invocationId).finally(this.release);
    };
    if (this.running < this.env.options.maximumParallelInvocationsPerClient) {
      start();
    } else if (this.waiting.length >= this.env.options.maxQueuedMessages) {
      this.conn.close(
        closeReason(
          CloseEvents.InboundOverflow,
          `Too many invocations waiting: more than ${this.env.options.maxQueuedMessages} queued behind the limit of ${this.env.options.maximumParallelInvocationsPerClient} parallel invocations (maxQueuedMessages, maximumParallelInvocationsPerClient).`,
        ),
      );
    } else {
      this.waiting.push(start);
      if (this.waiting.length >= PAUSE_AT && this.pending.size === 0 && this.clientStreams.size === 0) this.conn.pauseInbound();
    }
  }

  private readonly release = (): void => {
    const next = this.waiting.shift();
    if (!next) {
      this.running--;
      return;
    }
    if (this.waiting.length <= RESUME_AT) this.conn.resumeInbound();
    // The next queued invocation starts on a later turn of the event loop, after the I/O that is
    // waiting: one client pipelining heavy calls never holds the loop for the others for long. The
    // slot stays taken meanwhile, so a later arrival cannot overtake the queued one.
    nextTurn(() => {
      this.running--;
      if (!this.disposed) next();
    });
  };

  private async run(
    method: ResolvedMethod,
    args: unknown[],
    invocationId: string | undefined,
    streams?: ClientStream[],
  ): Promise<void> {
    try {
      let r = method.fn.apply(this.env.hub.bind(this.context), args as never[]);
      if (isThenable(r)) r = await r;
      if (invocationId === undefined) {
        if (r instanceof ReceiptedResult) r.settled(false);
        return;
      }
      // A shared result is encoded a slice at a time before its first caller of this protocol gets it.
      const shared = r instanceof ReceiptedResult ? r.result : r;
      const protocol = this.conn.protocol;
      if (shared instanceof PreEncoded && protocol && !shared.has(protocol)) await shared.prepare(protocol);
      if (isAsyncIterable(r)) {
        this.sendError(
          invocationId,
          `The client attempted to invoke the streaming '${method.name}' method with a non-streaming invocation.`,
        );
        return;
      }
      this.sendResult(invocationId, r);
    } catch (e) {
      if (invocationId !== undefined) this.sendError(invocationId, errorText(e));
      else this.env.log('debug', `Hub method '${method.name}' failed (no invocation id): ${errorText(e)}`);
    } finally {
      if (streams) for (const s of streams) this.clientStreams.delete(s.id);
    }
  }

  private find(m: InvocationMessage | StreamInvocationMessage): ResolvedMethod | undefined {
    const method = this.env.hub.find(m.target);
    if (!method) {
      if (m.invocationId !== undefined) this.sendError(m.invocationId, `Unknown hub method '${m.target}'`);
      else this.env.log('debug', `Ignored a non-blocking invocation of unknown hub method '${m.target}'.`);
    }
    return method;
  }

  private checkArity(
    method: ResolvedMethod,
    given: number,
    invocationId: string | undefined,
    streams: ClientStream[] | undefined,
  ): boolean {
    if (given === method.arity) return true;
    if (streams) for (const s of streams) this.clientStreams.delete(s.id);
    const error = `Failed to invoke '${method.name}': invocation provides ${given} argument(s) but target expects ${method.arity}.`;
    if (invocationId !== undefined) this.sendError(invocationId, error);
    else this.env.log('debug', error);
    return false;
  }

  private openStreams(ids: string[] | undefined): ClientStream[] | undefined {
    if (!ids) return undefined;
    // Its items come in from the client (see PAUSE_AT).
    this.conn.resumeInbound();
    const max = this.env.options.maxQueuedMessages;
    return ids.map((id) => {
      const s = new ClientStream(
        id,
        () =>
          this.conn.close(
            closeReason(CloseEvents.InboundOverflow, `Client stream '${id}' has more than ${max} unread items (maxQueuedMessages).`),
          ),
        max,
      );
      this.clientStreams.set(id, s);
      return s;
    });
  }

  // ---- server -> client streams ----

  private streamInvocation(m: StreamInvocationMessage): void {
    const method = this.find(m);
    if (!method) return;
    const streams = this.openStreams(m.streamIds);
    const args = streams ? m.arguments.concat(streams) : m.arguments;
    if (!this.checkArity(method, args.length, m.invocationId, streams)) return;
    void this.runStream(method, args, m.invocationId, streams);
  }

  private async runStream(
    method: ResolvedMethod,
    args: unknown[],
    id: string,
    streams: ClientStream[] | undefined,
  ): Promise<void> {
    const ac = new AbortController();
    this.serverStreams.set(id, ac);
    const onClose = () => ac.abort();
    this.connectionSignal.signal.addEventListener('abort', onClose, { once: true });
    let iterator: AsyncIterator<unknown> | undefined;
    try {
      const ctx: HubInvocationContext = { ...this.context, signal: ac.signal };
      let r = method.fn.apply(this.env.hub.bind(ctx), args as never[]);
      if (isThenable(r)) r = await r;
      if (!isAsyncIterable(r)) {
        if (r instanceof ReceiptedResult) r.settled(false);
        this.sendError(
          id,
          `The client attempted to invoke the non-streaming '${method.name}' method with a streaming invocation.`,
        );
        return;
      }
      iterator = r[Symbol.asyncIterator]();
      for (;;) {
        if (ac.signal.aborted) break;
        const wait = this.conn.whenWritable();
        if (wait) await wait;
        const next = await iterator.next();
        if (ac.signal.aborted) break;
        if (next.done) {
          iterator = undefined;
          this.conn.enqueue(new Outbound({ type: MessageType.Completion, invocationId: id, hasResult: false }));
          break;
        }
        this.conn.enqueue(new Outbound({ type: MessageType.StreamItem, invocationId: id, item: next.value }));
      }
    } catch (e) {
      iterator = undefined;
      if (!ac.signal.aborted) this.sendError(id, errorText(e));
    } finally {
      this.serverStreams.delete(id);
      this.connectionSignal.signal.removeEventListener('abort', onClose);
      if (streams) for (const s of streams) this.clientStreams.delete(s.id);
      // A cancelled stream: let the generator run its finally blocks.
      if (iterator?.return) iterator.return().catch(() => undefined);
    }
  }

  // ---- completions: client results and the end of client streams ----

  private completion(m: CompletionMessage): void {
    const p = this.pending.get(m.invocationId);
    if (p) {
      this.pending.delete(m.invocationId);
      p.timer.cancel();
      if (m.error !== undefined) p.reject(new Error(m.error));
      else p.resolve(m.result);
      return;
    }
    const s = this.clientStreams.get(m.invocationId);
    if (s) {
      this.clientStreams.delete(m.invocationId);
      s.end(m.error !== undefined ? new Error(m.error) : undefined);
    }
  }

  /** Invokes a client method that returns a result (client results). */
  invokeClient(method: string, args: unknown[], timeoutMs?: number): Promise<unknown> {
    if (this.disposed) return Promise.reject(new Error('The connection is closed.'));
    const ms = timeoutMs ?? this.env.options.clientResultTimeoutMs;
    // 's' keeps server-chosen ids apart from the ids clients choose for their streams.
    const id = 's' + ++this.nextResultId;
    return new Promise((resolve, reject) => {
      const timer = this.env.options.clock.setTimeout(() => {
        this.pending.delete(id);
        reject(new Error(`The client did not answer '${method}' within ${ms} ms.`));
      }, ms);
      this.pending.set(id, { resolve, reject, timer });
      // The answer comes in from the client: read again if the queue had paused reading.
      this.conn.resumeInbound();
      this.conn.enqueue(new Outbound({ type: MessageType.Invocation, invocationId: id, target: method, arguments: args }));
    });
  }

  // ---- replies ----

  private sendResult(invocationId: string, value: unknown): void {
    // withReceipt: the method wants to know when this Completion leaves (pre-encoded.ts).
    const receipted = value instanceof ReceiptedResult ? value : undefined;
    const result = receipted ? receipted.result : value;
    const settled = receipted?.settled;
    const out =
      result === undefined
        ? new Outbound({ type: MessageType.Completion, invocationId, hasResult: false }, undefined, settled)
        : new Outbound({ type: MessageType.Completion, invocationId, hasResult: true, result }, undefined, settled);
    const protocol = this.conn.protocol;
    if (protocol) {
      // Serialize now so a value the protocol cannot encode becomes an error the caller sees (a shared
      // result: its own bytes only, the rest is spliced when it is sent).
      try {
        if (result instanceof PreEncoded) result.chunks(protocol);
        else out.bytes(protocol, undefined);
      } catch (e) {
        out.settle(false);
        this.sendError(invocationId, `The result could not be serialized as ${protocol.name}: ${errorText(e)}`);
        return;
      }
    }
    this.conn.enqueue(out);
  }

  private sendError(invocationId: string, error: string): void {
    this.conn.enqueue(new Outbound({ type: MessageType.Completion, invocationId, error, hasResult: false }));
  }

  dispose(error: Error): void {
    if (this.disposed) return;
    this.disposed = true;
    this.waiting = [];
    this.connectionSignal.abort(error);
    for (const p of this.pending.values()) {
      p.timer.cancel();
      p.reject(new Error(`The connection closed before the client answered: ${error.message}`));
    }
    this.pending.clear();
    for (const s of this.clientStreams.values()) s.end(error);
    this.clientStreams.clear();
    for (const ac of this.serverStreams.values()) ac.abort();
  }
}
