// The diagnostics hub (mapped at /diag when CAM_DIAG=1): a fixed set of methods that conformance
// tests in any language drive with an official SignalR client. Its contract is public; keep it exact.
import { Hub } from '../signalr/hub';
import { HubError } from '../signalr/errors';

/** Waits `ms`, or less when the signal aborts. */
function sleep(ms: number, signal: AbortSignal): Promise<void> {
  return new Promise((resolve) => {
    if (signal.aborted) return resolve();
    const done = () => {
      clearTimeout(timer);
      signal.removeEventListener('abort', done);
      resolve();
    };
    const timer = setTimeout(done, ms);
    signal.addEventListener('abort', done, { once: true });
  });
}

function finiteNumber(value: unknown, name: string): number {
  if (typeof value !== 'number' || !Number.isFinite(value)) {
    throw new HubError(`${name} must be a finite number, got ${value === null ? 'null' : typeof value}.`);
  }
  return value;
}

function groupName(value: unknown): string {
  if (typeof value !== 'string' || value.length === 0) throw new HubError('group must be a non-empty string.');
  return value;
}

export class DiagHub extends Hub {
  Echo(x: unknown): unknown {
    return x;
  }

  Throw(message: unknown): never {
    throw new HubError(typeof message === 'string' ? message : String(message));
  }

  /** Streams 0..count-1, one every delayMs; stops early when the client cancels. */
  async *Counter(count: unknown, delayMs: unknown): AsyncGenerator<number> {
    const n = finiteNumber(count, 'count');
    const delay = finiteNumber(delayMs, 'delayMs');
    if (n < 0 || n > 1_000_000) throw new HubError('count must be between 0 and 1000000.');
    if (delay < 0 || delay > 60_000) throw new HubError('delayMs must be between 0 and 60000.');
    for (let i = 0; i < n; i++) {
      if (this.signal.aborted) return;
      // Wait before every item, the first too: clients that attach their stream handler just after
      // sending the invocation (signalrcore does) would otherwise miss item 0.
      if (delay > 0) await sleep(delay, this.signal);
      if (this.signal.aborted) return;
      yield i;
    }
  }

  /** Sums a client-to-server stream of numbers. */
  async Sum(stream: AsyncIterable<unknown>): Promise<number> {
    let total = 0;
    for await (const x of stream) total += finiteNumber(x, 'stream item');
    return total;
  }

  Broadcast(x: unknown): void {
    this.clients.all.send('Broadcast', [x]);
  }

  /** Completes once the membership holds everywhere (with a backplane: once this process hears the group). */
  JoinGroup(g: unknown): Promise<void> {
    return this.groups.add(this.context.connectionId, groupName(g));
  }

  LeaveGroup(g: unknown): Promise<void> {
    return this.groups.remove(this.context.connectionId, groupName(g));
  }

  SendToGroup(g: unknown, x: unknown): void {
    const name = groupName(g);
    this.clients.group(name).send('GroupMessage', [name, x]);
  }

  /** Asks the caller's client method `Ask(x)` for a result and returns it. */
  AskClient(x: unknown): Promise<unknown> {
    return this.clients.caller.invoke('Ask', [x]);
  }

  ConnectionId(): string {
    return this.context.connectionId;
  }
}
