// A HubContext that records what is sent to each connection, for unit tests of the fan-out with no
// SignalR server. Group membership is kept, so group sends reach their members (but the excluded).
// Receipts (`settled`) are told at once, or held while a connection is `blocked` and told when it
// is released: a slow receiver whose previous message has not left.
import type { ClientProxy, HubContext, SendOptions, SingleClientProxy } from '../../../../src/signalr/types';

export interface Sent {
  method: string;
  payload: unknown;
  options: SendOptions | undefined;
}

export class RecordingHub {
  readonly sent = new Map<string, Sent[]>();
  private readonly members = new Map<string, Set<string>>();
  private readonly blocked = new Map<string, ((sent: boolean) => void)[]>();

  readonly context: HubContext = {
    clients: {
      all: this.proxy(() => this.everyone()),
      allExcept: (ids) => this.proxy(() => this.everyone().filter((c) => !ids.includes(c))),
      client: (id) => this.single(id),
      clients: (ids) => this.proxy(() => [...ids]),
      group: (name) => this.proxy(() => [...(this.members.get(name) ?? [])]),
      groups: (names) => this.proxy(() => [...new Set(names.flatMap((n) => [...(this.members.get(n) ?? [])]))]),
      groupExcept: (name, ids) => this.proxy(() => [...(this.members.get(name) ?? [])].filter((c) => !ids.includes(c))),
      user: () => this.proxy(() => []),
      users: () => this.proxy(() => []),
    },
    groups: {
      add: async (connectionId, group) => {
        (this.members.get(group) ?? this.members.set(group, new Set()).get(group)!).add(connectionId);
      },
      remove: async (connectionId, group) => {
        this.members.get(group)?.delete(connectionId);
      },
    },
    connectionIds: () => this.everyone(),
    abort: () => undefined,
  };

  /** What one connection got as client method `method`, in order. */
  of<T = unknown>(connectionId: string, method: string): T[] {
    return (this.sent.get(connectionId) ?? []).filter((s) => s.method === method).map((s) => s.payload as T);
  }

  clear(): void {
    this.sent.clear();
  }

  /** Holds the receipts of messages to `connectionId` until `release`. */
  block(connectionId: string): void {
    if (!this.blocked.has(connectionId)) this.blocked.set(connectionId, []);
  }

  /** Tells the held receipts (every message left) and stops holding them. */
  release(connectionId: string): void {
    const held = this.blocked.get(connectionId) ?? [];
    this.blocked.delete(connectionId);
    for (const settle of held) settle(true);
  }

  private everyone(): string[] {
    return [...this.sent.keys()];
  }

  private record(connectionId: string, method: string, args: unknown[], options: SendOptions | undefined): void {
    (this.sent.get(connectionId) ?? this.sent.set(connectionId, []).get(connectionId)!).push({ method, payload: args[0], options });
  }

  private proxy(receivers: () => string[]): ClientProxy {
    return {
      send: (method, args, options) => {
        for (const id of receivers()) this.record(id, method, args, options);
      },
    };
  }

  private single(connectionId: string): SingleClientProxy {
    return {
      send: (method, args, options) => {
        this.record(connectionId, method, args, options);
        const settled = options?.settled;
        if (!settled) return;
        const held = this.blocked.get(connectionId);
        if (held) held.push(settled);
        else settled(true);
      },
      invoke: async () => undefined,
    };
  }
}
