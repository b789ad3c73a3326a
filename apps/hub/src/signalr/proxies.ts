// Send targets. A send builds one Outbound and hands it, with a Target saying who it is for, to the
// endpoint: the endpoint gives it to every target connection of this process (the message is
// serialized once per hub protocol whatever the number of receivers) and, with a backplane,
// publishes it once for the other processes.
import type { Target } from './backplane/types';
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

/** What a proxy needs from the hub endpoint. */
export interface Registry {
  /** Delivers to the matching connections of this process and, with a backplane, of the others. */
  send(target: Target, out: Outbound, method: string, args: unknown[]): void;
  /** A client result from a connection, wherever it lives. */
  invokeClient(connectionId: string, method: string, args: unknown[], timeoutMs: number | undefined): Promise<unknown>;
}

function message(method: string, args: unknown[], options: SendOptions | undefined): Outbound {
  if (typeof method !== 'string' || method.length === 0) {
    throw new TypeError('send: method must be a non-empty string.');
  }
  if (!Array.isArray(args)) throw new TypeError(`send('${method}'): args must be an array.`);
  return new Outbound({ type: MessageType.Invocation, target: method, arguments: args }, options?.coalesceKey, options?.settled);
}

class TargetProxy implements ClientProxy {
  constructor(
    private readonly registry: Registry,
    private readonly target: Target,
  ) {}
  send(method: string, args: unknown[], options?: SendOptions): void {
    this.registry.send(this.target, message(method, args, options), method, args);
  }
}

class SingleProxy implements SingleClientProxy {
  private readonly target: Target;
  constructor(
    private readonly registry: Registry,
    private readonly connectionId: string,
  ) {
    this.target = { kind: 'connections', ids: [connectionId] };
  }
  send(method: string, args: unknown[], options?: SendOptions): void {
    this.registry.send(this.target, message(method, args, options), method, args);
  }
  invoke(method: string, args: unknown[], options?: { timeoutMs?: number }): Promise<unknown> {
    return this.registry.invokeClient(this.connectionId, method, args, options?.timeoutMs);
  }
}

function names(list: readonly string[], what: string): string[] {
  if (!Array.isArray(list)) throw new TypeError(`${what} must be an array of strings.`);
  return [...new Set(list)];
}

export class Clients implements HubClients {
  readonly all: ClientProxy;
  constructor(protected readonly registry: Registry) {
    this.all = new TargetProxy(registry, { kind: 'all' });
  }
  allExcept(connectionIds: readonly string[]): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'all', except: new Set(connectionIds) });
  }
  client(connectionId: string): SingleClientProxy {
    return new SingleProxy(this.registry, connectionId);
  }
  clients(connectionIds: readonly string[]): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'connections', ids: names(connectionIds, 'clients: connectionIds') });
  }
  group(name: string): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'groups', names: [name] });
  }
  groups(groupNames: readonly string[]): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'groups', names: names(groupNames, 'groups: names') });
  }
  groupExcept(name: string, connectionIds: readonly string[]): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'groups', names: [name], except: new Set(connectionIds) });
  }
  user(userId: string): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'users', ids: [userId] });
  }
  users(userIds: readonly string[]): ClientProxy {
    return new TargetProxy(this.registry, { kind: 'users', ids: names(userIds, 'users: userIds') });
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
