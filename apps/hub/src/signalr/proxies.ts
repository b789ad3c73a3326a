// Send targets. A send builds one Outbound and hands it to every target connection, so the
// message is serialized once per hub protocol whatever the number of receivers.
import type { ServerConnection } from './connection';
import type { Invocations } from './invocations';
import { MessageType } from './messages';
import { Outbound } from './outbound';
import type {
  ClientProxy,
  GroupManager,
  HubCallerClients,
  HubClients,
  SendOptions,
  SingleClientProxy,
} from './types';

/** The connection registry a proxy reads; implemented by the hub endpoint. */
export interface Registry {
  readonly connections: ReadonlyMap<string, ServerConnection>;
  readonly groupMembers: ReadonlyMap<string, ReadonlySet<ServerConnection>>;
  invocationsOf(conn: ServerConnection): Invocations | undefined;
}

function message(method: string, args: unknown[], options: SendOptions | undefined): Outbound {
  if (typeof method !== 'string' || method.length === 0) {
    throw new TypeError('send: method must be a non-empty string.');
  }
  if (!Array.isArray(args)) throw new TypeError(`send('${method}'): args must be an array.`);
  return new Outbound({ type: MessageType.Invocation, target: method, arguments: args }, options?.coalesceKey);
}

class SelectProxy implements ClientProxy {
  constructor(private readonly targets: () => Iterable<ServerConnection>) {}
  send(method: string, args: unknown[], options?: SendOptions): void {
    const out = message(method, args, options);
    for (const c of this.targets()) c.enqueue(out);
  }
}

class SingleProxy implements SingleClientProxy {
  constructor(
    private readonly registry: Registry,
    private readonly connectionId: string,
  ) {}
  send(method: string, args: unknown[], options?: SendOptions): void {
    const out = message(method, args, options);
    this.registry.connections.get(this.connectionId)?.enqueue(out);
  }
  invoke(method: string, args: unknown[], options?: { timeoutMs?: number }): Promise<unknown> {
    const conn = this.registry.connections.get(this.connectionId);
    const inv = conn && this.registry.invocationsOf(conn);
    if (!inv) return Promise.reject(new Error(`Connection '${this.connectionId}' is not connected.`));
    return inv.invokeClient(method, args, options?.timeoutMs);
  }
}

function* except(conns: Iterable<ServerConnection>, excluded: ReadonlySet<string>): Iterable<ServerConnection> {
  for (const c of conns) if (!excluded.has(c.connectionId)) yield c;
}

function* union(registry: Registry, names: readonly string[]): Iterable<ServerConnection> {
  if (names.length === 1) {
    const members = registry.groupMembers.get(names[0]);
    if (members) yield* members;
    return;
  }
  const seen = new Set<ServerConnection>();
  for (const name of names) {
    const members = registry.groupMembers.get(name);
    if (!members) continue;
    for (const c of members) {
      if (seen.has(c)) continue;
      seen.add(c);
      yield c;
    }
  }
}

function* pick(registry: Registry, ids: readonly string[]): Iterable<ServerConnection> {
  for (const id of new Set(ids)) {
    const c = registry.connections.get(id);
    if (c) yield c;
  }
}

export class Clients implements HubClients {
  readonly all: ClientProxy;
  constructor(protected readonly registry: Registry) {
    this.all = new SelectProxy(() => registry.connections.values());
  }
  allExcept(connectionIds: readonly string[]): ClientProxy {
    const ex = new Set(connectionIds);
    return new SelectProxy(() => except(this.registry.connections.values(), ex));
  }
  client(connectionId: string): SingleClientProxy {
    return new SingleProxy(this.registry, connectionId);
  }
  clients(connectionIds: readonly string[]): ClientProxy {
    const ids = [...connectionIds];
    return new SelectProxy(() => pick(this.registry, ids));
  }
  group(name: string): ClientProxy {
    return new SelectProxy(() => union(this.registry, [name]));
  }
  groups(names: readonly string[]): ClientProxy {
    const list = [...names];
    return new SelectProxy(() => union(this.registry, list));
  }
  groupExcept(name: string, connectionIds: readonly string[]): ClientProxy {
    const ex = new Set(connectionIds);
    return new SelectProxy(() => except(union(this.registry, [name]), ex));
  }
}

export class CallerClients extends Clients implements HubCallerClients {
  readonly caller: SingleClientProxy;
  readonly others: ClientProxy;
  constructor(registry: Registry, private readonly callerId: string) {
    super(registry);
    this.caller = new SingleProxy(registry, callerId);
    this.others = this.allExcept([callerId]);
  }
  othersInGroup(name: string): ClientProxy {
    return this.groupExcept(name, [this.callerId]);
  }
}

export type { GroupManager };
