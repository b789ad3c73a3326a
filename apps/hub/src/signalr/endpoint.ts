// One mapped hub: its connections, groups, periodic duties and the HubContext apps use.
import { randomBytes } from 'node:crypto';
import type { Timer } from './clock';
import { CloseEvents, closeReason, type CloseReason } from './close';
import { LimitError } from './errors';
import { ServerConnection, type ConnectionHost } from './connection';
import { resolveHub, type Hub, type ResolvedHub } from './hub';
import { Invocations } from './invocations';
import type { ResolvedHubOptions } from './options';
import type { HubProtocolCodec } from './protocols/protocol';
import type { Outbound } from './outbound';
import { CallerClients, Clients, type Registry } from './proxies';
import type { BackplaneHost, HubBackplane, Target } from './backplane/types';
import type { GroupManager, HubContext, HubDefinition, HubInvocationContext } from './types';

const DONE: Promise<void> = Promise.resolve();

/** How long a closed connection's id keeps answering (a late long poll gets 204, not 404). */
export const TOMBSTONE_MS = 5000;

export type Logger = (level: 'debug' | 'warn' | 'error', message: string) => void;

/** 16 random bytes, URL-safe: used for connection ids and the secret connection tokens. */
export function newId(): string {
  return randomBytes(16).toString('base64url');
}

export class HubEndpoint implements ConnectionHost, Registry, HubContext, BackplaneHost {
  readonly hub: ResolvedHub;
  /** Every connection by transport id (token), from negotiate until shortly after it closed. */
  readonly byToken = new Map<string, ServerConnection>();
  /** Connections that completed the handshake, by connection id. */
  readonly connections = new Map<string, ServerConnection>();
  readonly groupMembers = new Map<string, Set<ServerConnection>>();
  private readonly memberships = new Map<ServerConnection, Set<string>>();
  /** Connections by user identifier (HubOptions.userIdentifier), and each connection's identifier. */
  private readonly userMembers = new Map<string, Set<ServerConnection>>();
  private readonly userOf = new Map<ServerConnection, string>();
  /** Carries this hub's sends, group changes and client results to other processes, when configured. */
  readonly backplane: HubBackplane | undefined;
  private readonly invocations = new Map<ServerConnection, Invocations>();
  readonly clients: Clients;
  readonly groups: GroupManager;
  private readonly timer: Timer;
  /** Period of the timer that checks every connection's timeouts and sends keep-alives. */
  readonly tickMs: number;
  /** Closed connections stay findable briefly so a late long poll gets 204, not 404. */
  private readonly tombstones = new Map<string, number>();
  /** Connections created and not yet closed. */
  private open = 0;
  /** Negotiated connections without a transport, by remote address. */
  private readonly pendingByAddress = new Map<string, number>();
  private pending = 0;

  constructor(
    readonly path: string,
    hub: Hub | HubDefinition,
    readonly options: ResolvedHubOptions,
    readonly protocols: ReadonlyMap<string, HubProtocolCodec>,
    private readonly logger: Logger,
  ) {
    this.hub = resolveHub(hub);
    this.clients = new Clients(this);
    this.groups = {
      add: (connectionId, group) => this.addToGroup(connectionId, group),
      remove: (connectionId, group) => this.removeFromGroup(connectionId, group),
    };
    this.backplane = options.backplane?.attach(this);
    const o = options;
    // Fine enough that every timeout fires within a fraction of itself after it is due.
    this.tickMs = Math.max(5, Math.min(1000, o.keepAliveIntervalMs / 2, o.clientTimeoutMs / 4, o.handshakeTimeoutMs / 2));
    this.timer = o.clock.setInterval(() => this.tick(), this.tickMs);
  }

  log(level: 'debug' | 'warn' | 'error', message: string): void {
    this.logger(level, message);
  }

  get clock() {
    return this.options.clock;
  }

  /** A new connection, as negotiate (or a WebSocket without negotiate) creates it. */
  create(opts: { user: unknown; negotiateVersion: number; statefulRequested: boolean; remoteAddress?: string; pending?: boolean }): ServerConnection {
    try {
      return this.admit(opts);
    } catch (e) {
      if (e instanceof LimitError) this.options.onLimitRefused?.(e.limit);
      throw e;
    }
  }

  private admit(opts: { user: unknown; negotiateVersion: number; statefulRequested: boolean; remoteAddress?: string; pending?: boolean }): ServerConnection {
    const o = this.options;
    if (this.open >= o.maxConnections) {
      throw new LimitError(503, 'maxConnections', `Connection limit reached: ${this.open} connections are open (maxConnections=${o.maxConnections}).`);
    }
    const address = opts.remoteAddress ?? 'unknown';
    if (opts.pending) {
      if (this.pending >= o.maxPendingNegotiates) {
        throw new LimitError(503, 'maxPendingNegotiates', `Too many pending negotiates: ${this.pending} negotiated connections opened no transport yet (maxPendingNegotiates=${o.maxPendingNegotiates}).`);
      }
      const mine = this.pendingByAddress.get(address) ?? 0;
      if (mine >= o.maxPendingNegotiatesPerAddress) {
        throw new LimitError(
          429,
          'maxPendingNegotiatesPerAddress',
          `Too many pending negotiates from ${address}: ${mine} negotiated connections opened no transport yet (maxPendingNegotiatesPerAddress=${o.maxPendingNegotiatesPerAddress}).`,
        );
      }
      this.pendingByAddress.set(address, mine + 1);
      this.pending++;
    }
    const connectionId = newId();
    const token = opts.negotiateVersion >= 1 ? newId() : connectionId;
    const conn = new ServerConnection(connectionId, token, this, opts.user, opts.statefulRequested);
    if (opts.pending) conn.pendingAddress = address;
    this.open++;
    this.byToken.set(token, conn);
    return conn;
  }

  /** The connection opened its transport or closed: it no longer counts as a pending negotiate. */
  settled(conn: ServerConnection): void {
    const address = conn.pendingAddress;
    if (address === undefined) return;
    conn.pendingAddress = undefined;
    this.pending--;
    const mine = (this.pendingByAddress.get(address) ?? 1) - 1;
    if (mine <= 0) this.pendingByAddress.delete(address);
    else this.pendingByAddress.set(address, mine);
  }

  // ---- ConnectionHost ----

  connected(conn: ServerConnection): Invocations {
    this.connections.set(conn.connectionId, conn);
    const inv = new Invocations(conn, {
      hub: this.hub,
      clients: new CallerClients(this, conn.connectionId),
      groups: this.groups,
      options: this.options,
      log: this.logger,
    });
    this.invocations.set(conn, inv);
    const userId = this.options.userIdentifier(conn.user);
    let firstOfUser = false;
    if (userId !== undefined) {
      this.userOf.set(conn, userId);
      let members = this.userMembers.get(userId);
      if (!members) this.userMembers.set(userId, (members = new Set()));
      firstOfUser = members.size === 0;
      members.add(conn);
    }
    const hook = this.hub.onConnected;
    const bp = this.backplane;
    if (!hook && !bp) {
      queueMicrotask(() => conn.ready());
    } else {
      // With a backplane the connection's own channel is subscribed before the handshake answer
      // (reachable below); the hub's onConnected also waits for its user's channel.
      const reachable = bp && firstOfUser ? bp.userJoined(userId!) : DONE;
      reachable
        .then(() => (hook ? hook.call(this.hub.bind(inv.context)) : undefined))
        .then(
          () => conn.ready(),
          (e: unknown) => conn.close(closeReason(CloseEvents.ServerError, `onConnected failed: ${e instanceof Error ? e.message : String(e)}`)),
        );
    }
    return inv;
  }

  disconnected(conn: ServerConnection, error: Error | undefined, reason: CloseReason): void {
    const inv = this.invocations.get(conn);
    this.connections.delete(conn.connectionId);
    const bp = this.backplane;
    const groups = this.memberships.get(conn);
    if (groups) {
      for (const g of groups) {
        const members = this.groupMembers.get(g);
        members?.delete(conn);
        if (members && members.size === 0) {
          this.groupMembers.delete(g);
          bp?.groupLeft(g);
        }
      }
      this.memberships.delete(conn);
    }
    const userId = this.userOf.get(conn);
    if (userId !== undefined) {
      this.userOf.delete(conn);
      const members = this.userMembers.get(userId);
      members?.delete(conn);
      if (members && members.size === 0) {
        this.userMembers.delete(userId);
        bp?.userLeft(userId);
      }
    }
    bp?.disconnected(conn.connectionId);
    this.invocations.delete(conn);
    const hook = this.hub.onDisconnected;
    if (hook && inv) {
      Promise.resolve()
        .then(() => hook.call(this.hub.bind(inv.context as HubInvocationContext), error, reason))
        .catch((e: unknown) => this.logger('warn', `onDisconnected failed: ${e instanceof Error ? e.message : String(e)}`));
    }
  }

  /** With a backplane, the handshake answer waits until other processes can reach the connection. */
  reachable(conn: ServerConnection): Promise<void> | undefined {
    return this.backplane?.connected(conn.connectionId);
  }

  forget(conn: ServerConnection): void {
    // A connection that closed while its handshake waited for reachable() was subscribed too.
    this.backplane?.disconnected(conn.connectionId);
    this.settled(conn);
    this.open--;
    this.tombstones.set(conn.token, this.options.clock.now());
  }

  invocationsOf(conn: ServerConnection): Invocations | undefined {
    return this.invocations.get(conn);
  }

  // ---- sends and client results (Registry, BackplaneHost) ----

  send(target: Target, out: Outbound, method: string, args: unknown[]): void {
    const bp = this.backplane;
    if (target.kind === 'connections') {
      // Only the ids that are not here go to the other processes (none: nothing is published).
      const missing: string[] = [];
      this.deliver(target, out, missing);
      if (missing.length > 0) {
        if (bp) bp.publish(missing.length === target.ids.length ? target : { kind: 'connections', ids: missing }, method, args, out.coalesceKey);
        // A receipt (one receiver) for a connection that is not here: handed on, or nowhere to go.
        out.settle(bp !== undefined);
      }
      return;
    }
    if (!bp) {
      this.deliver(target, out);
      return;
    }
    this.deliver(target, out);
    bp.publish(target, method, args, out.coalesceKey);
  }

  /** Gives `out` to the matching connections of this process; ids not found here go to `missing`. */
  deliver(target: Target, out: Outbound, missing?: string[]): void {
    switch (target.kind) {
      case 'all': {
        const ex = target.except;
        for (const c of this.connections.values()) if (ex === undefined || !ex.has(c.connectionId)) c.enqueue(out);
        return;
      }
      case 'groups':
        this.deliverToSets(this.groupMembers, target.names, target.except, out);
        return;
      case 'users':
        this.deliverToSets(this.userMembers, target.ids, undefined, out);
        return;
      case 'connections':
        for (const id of target.ids) {
          const c = this.connections.get(id);
          if (c) c.enqueue(out);
          else missing?.push(id);
        }
        return;
    }
  }

  /** The union of some named sets, each connection once. */
  private deliverToSets(
    sets: ReadonlyMap<string, ReadonlySet<ServerConnection>>,
    names: readonly string[],
    except: ReadonlySet<string> | undefined,
    out: Outbound,
  ): void {
    if (names.length === 1) {
      const members = sets.get(names[0]);
      if (members) for (const c of members) if (except === undefined || !except.has(c.connectionId)) c.enqueue(out);
      return;
    }
    const seen = new Set<ServerConnection>();
    for (const name of names) {
      const members = sets.get(name);
      if (!members) continue;
      for (const c of members) {
        if (seen.has(c) || (except !== undefined && except.has(c.connectionId))) continue;
        seen.add(c);
        c.enqueue(out);
      }
    }
  }

  invokeClient(connectionId: string, method: string, args: unknown[], timeoutMs: number | undefined): Promise<unknown> {
    const conn = this.connections.get(connectionId);
    const inv = conn && this.invocations.get(conn);
    if (inv) return inv.invokeClient(method, args, timeoutMs);
    if (this.backplane) return this.backplane.invokeRemote(connectionId, method, args, timeoutMs ?? this.options.clientResultTimeoutMs);
    return Promise.reject(new Error(`Connection '${connectionId}' is not connected.`));
  }

  invokeLocal(connectionId: string, method: string, args: unknown[], timeoutMs: number): Promise<unknown> {
    const conn = this.connections.get(connectionId);
    const inv = conn && this.invocations.get(conn);
    if (!inv) return Promise.reject(new Error(`Connection '${connectionId}' is not connected.`));
    return inv.invokeClient(method, args, timeoutMs);
  }

  // ---- groups ----

  /** A rejection nobody awaits is logged, never left unhandled. */
  private watched(p: Promise<void>): Promise<void> {
    p.catch((e: unknown) => this.logger('warn', e instanceof Error ? e.message : String(e)));
    return p;
  }

  private addToGroup(connectionId: string, group: string): Promise<void> {
    if (typeof group !== 'string') throw new TypeError('groups.add: group must be a string.');
    const conn = this.connections.get(connectionId);
    if (!conn) return this.backplane ? this.watched(this.backplane.groupRemote(connectionId, group, true)) : DONE;
    let members = this.groupMembers.get(group);
    const first = !members;
    if (!members) this.groupMembers.set(group, (members = new Set()));
    members.add(conn);
    let mine = this.memberships.get(conn);
    if (!mine) this.memberships.set(conn, (mine = new Set()));
    mine.add(group);
    return first && this.backplane ? this.watched(this.backplane.groupJoined(group)) : DONE;
  }

  private removeFromGroup(connectionId: string, group: string): Promise<void> {
    if (typeof group !== 'string') throw new TypeError('groups.remove: group must be a string.');
    const conn = this.connections.get(connectionId);
    if (!conn) return this.backplane ? this.watched(this.backplane.groupRemote(connectionId, group, false)) : DONE;
    const members = this.groupMembers.get(group);
    if (members) {
      members.delete(conn);
      if (members.size === 0) {
        this.groupMembers.delete(group);
        this.backplane?.groupLeft(group);
      }
    }
    this.memberships.get(conn)?.delete(group);
    return DONE;
  }

  async groupLocal(connectionId: string, group: string, add: boolean): Promise<boolean> {
    if (!this.connections.has(connectionId)) return false;
    await (add ? this.addToGroup(connectionId, group) : this.removeFromGroup(connectionId, group));
    return true;
  }

  // ---- HubContext ----

  connectionIds(): string[] {
    return [...this.connections.keys()];
  }

  abort(connectionId: string, error?: string): void {
    this.connections.get(connectionId)?.close(closeReason(CloseEvents.Aborted, error));
  }

  // ---- timers ----

  private tick(): void {
    const now = this.options.clock.now();
    for (const conn of this.byToken.values()) conn.tick(now);
    for (const [token, at] of this.tombstones) {
      if (now - at > TOMBSTONE_MS) {
        this.tombstones.delete(token);
        const c = this.byToken.get(token);
        if (c && c.state === 'closed') this.byToken.delete(token);
      }
    }
  }

  /** Closes every connection (server shutdown). */
  shutdown(): void {
    this.timer.cancel();
    // allowReconnect: clients with automatic reconnect try again (another instance may be up by then).
    const reason = closeReason(CloseEvents.ServerShutdown, 'Server is shutting down.');
    for (const conn of [...this.byToken.values()]) conn.close(reason, { allowReconnect: true });
    this.byToken.clear();
    this.tombstones.clear();
    this.backplane?.close();
  }
}
