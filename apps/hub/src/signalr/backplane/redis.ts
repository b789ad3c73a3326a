// The Redis backplane: hubs mapped at the same path on several processes share their sends, groups
// and client results through Redis pub/sub (node-redis). One instance per process serves every hub;
// README.md (this folder) has the channel layout and the failure rules.
import { randomBytes } from 'node:crypto';
import { createClient } from 'redis';
import type { Timer } from '../clock';
import { MessageType } from '../messages';
import { Outbound } from '../outbound';
import { Kind, decode, encodeAck, encodeGroup, encodeInvoke, encodeResult, encodeSend } from './codec';
import type { Backplane, BackplaneHost, HubBackplane, Target } from './types';

export interface RedisBackplaneOptions {
  /** `redis://host:port` (node-redis URL syntax). */
  url: string;
  /** First part of every channel name (default `signalr`); the hub's path follows. */
  prefix?: string;
  /** How long a group change for a connection on another process waits for its acknowledgement (10 s). */
  groupAckTimeoutMs?: number;
  /**
   * While client results wait on other processes, how often the caller checks that the target
   * connection is still held by some process (1 s). A call whose connection vanished fails at the
   * second check that finds it gone, so a process that dies mid-call fails its calls within about
   * two of these intervals.
   */
  livenessIntervalMs?: number;
  /** A new connection, group or user waits at most this long for its subscription (2 s) before going on. */
  subscribeWaitMs?: number;
  /** Longest pause between reconnect attempts to Redis (1 s). */
  maxReconnectDelayMs?: number;
  log?: (level: 'debug' | 'warn' | 'error', message: string) => void;
}

/** Counters of one process's backplane, for /metrics and /healthz. */
export interface BackplaneStats {
  /** Both Redis connections are up (publishing and subscribed). */
  readonly up: boolean;
  /** Messages published (sends, group changes, client results and their answers). */
  readonly published: number;
  /**
   * Messages not published because Redis was unreachable: sends to other processes lost (pub/sub is
   * at-most-once), and the group changes and client results that failed because of it.
   */
  readonly dropped: number;
  /** Messages received from other processes. */
  readonly received: number;
  /** Received messages that could not be read (logged, ignored). */
  readonly malformed: number;
  /** Times the backplane lost Redis. */
  readonly outages: number;
}

export type BackplaneStatus = { readonly up: true } | { readonly up: false; readonly reason: string };

type Client = ReturnType<typeof createClient>;
type Listener = (message: Buffer, channel: Buffer) => void;

const DONE: Promise<void> = Promise.resolve();

function errorText(e: unknown): string {
  return e instanceof Error ? e.message : String(e);
}

export class RedisBackplane implements Backplane {
  /** This process's id on the channels (its return channel and the origin of what it publishes). */
  readonly serverId = randomBytes(9).toString('base64url');
  readonly prefix: string;
  readonly groupAckTimeoutMs: number;
  readonly livenessIntervalMs: number;
  readonly subscribeWaitMs: number;
  private readonly pub: Client;
  private readonly sub: Client;
  private readonly hubs = new Set<RedisHubBackplane>();
  private readonly statusListeners = new Set<(status: BackplaneStatus) => void>();
  private readonly log: NonNullable<RedisBackplaneOptions['log']>;
  private counters = { published: 0, dropped: 0, received: 0, malformed: 0, outages: 0 };
  private wasUp = false;
  private everUp = false;
  private closed = false;
  /** Resolves once both connections are up the first time. */
  readonly ready: Promise<void>;

  constructor(options: RedisBackplaneOptions) {
    if (typeof options?.url !== 'string' || options.url === '') throw new TypeError("RedisBackplane: 'url' must be a redis:// URL.");
    this.prefix = options.prefix ?? 'signalr';
    this.groupAckTimeoutMs = positive('groupAckTimeoutMs', options.groupAckTimeoutMs, 10_000);
    this.livenessIntervalMs = positive('livenessIntervalMs', options.livenessIntervalMs, 1000);
    this.subscribeWaitMs = positive('subscribeWaitMs', options.subscribeWaitMs, 2000);
    const maxDelay = positive('maxReconnectDelayMs', options.maxReconnectDelayMs, 1000);
    this.log = options.log ?? ((level, message) => level !== 'debug' && console.error(`[signalr backplane] ${level}: ${message}`));
    const socket = { reconnectStrategy: (retries: number) => Math.min(50 * 2 ** Math.min(retries, 10), maxDelay), connectTimeout: 5000 };
    // Publishing never queues while Redis is away: a send then fails at once and is counted as dropped.
    this.pub = createClient({ url: options.url, socket, disableOfflineQueue: true, RESP: 2 });
    // Subscriptions made while Redis is away wait, and node-redis subscribes everything again on reconnect.
    this.sub = createClient({ url: options.url, socket, RESP: 2 });
    for (const [name, client] of [['publisher', this.pub], ['subscriber', this.sub]] as const) {
      client.on('error', (e: unknown) => this.changed(`${name}: ${errorText(e)}`));
      client.on('end', () => this.changed(`${name}: connection closed`));
      client.on('reconnecting', () => this.changed(`${name}: reconnecting`));
      client.on('ready', () => this.changed(`${name}: ready`));
    }
    this.ready = Promise.all([this.pub.connect(), this.sub.connect()]).then(() => undefined);
    this.ready.catch((e: unknown) => this.log('error', `cannot connect to Redis: ${errorText(e)}`));
  }

  get up(): boolean {
    return !this.closed && this.pub.isReady && this.sub.isReady;
  }

  stats(): BackplaneStats {
    return { up: this.up, ...this.counters };
  }

  /** Called on every change of Redis status (down with the reason, up again); returns an unsubscribe. */
  onStatus(listener: (status: BackplaneStatus) => void): () => void {
    this.statusListeners.add(listener);
    return () => this.statusListeners.delete(listener);
  }

  attach(host: BackplaneHost): HubBackplane {
    const hub = new RedisHubBackplane(this, host, `${this.prefix}:${host.path}`);
    this.hubs.add(hub);
    return hub;
  }

  /** Stops both connections (the hubs attached keep working in-process). */
  async close(): Promise<void> {
    if (this.closed) return;
    this.closed = true;
    for (const hub of this.hubs) hub.redisLost('the backplane was closed');
    await Promise.allSettled([this.pub.close(), this.sub.close()]);
  }

  // ---- for the hubs ----

  detach(hub: RedisHubBackplane): void {
    this.hubs.delete(hub);
  }

  /** Resolves with the number of processes that received it, or undefined when it could not be published. */
  publish(channel: string, message: Buffer): Promise<number | undefined> {
    if (!this.up) {
      this.counters.dropped++;
      return Promise.resolve(undefined);
    }
    this.counters.published++;
    return this.pub.publish(channel, message).then(
      (n) => Number(n),
      () => {
        this.counters.published--;
        this.counters.dropped++;
        return undefined;
      },
    );
  }

  subscribe(channel: string, listener: Listener): Promise<void> {
    return this.sub.subscribe(channel, listener, true);
  }

  unsubscribe(channel: string, listener: Listener): void {
    if (this.closed) return;
    this.sub.unsubscribe(channel, listener, true).catch(() => undefined);
  }

  /** How many processes listen to each channel (PUBSUB NUMSUB); undefined when Redis is away. */
  async listeners(channels: string[]): Promise<Map<string, number> | undefined> {
    if (!this.up) return undefined;
    try {
      const reply = await this.pub.pubSubNumSub(channels);
      return new Map(Object.entries(reply).map(([k, v]) => [k, Number(v)]));
    } catch {
      return undefined;
    }
  }

  /** Waits for a subscription, at most subscribeWaitMs, and not at all while Redis is away. */
  bounded(p: Promise<void>, host: BackplaneHost, what: string): Promise<void> {
    p.catch((e: unknown) => host.log('warn', `backplane: subscribing ${what} failed: ${errorText(e)}`));
    if (!this.up) return DONE;
    return new Promise<void>((resolve) => {
      const timer = host.clock.setTimeout(() => {
        host.log('warn', `backplane: subscribing ${what} took more than ${this.subscribeWaitMs} ms (subscribeWaitMs); going on`);
        resolve();
      }, this.subscribeWaitMs);
      p.then(
        () => (timer.cancel(), resolve()),
        () => (timer.cancel(), resolve()),
      );
    });
  }

  received(): void {
    this.counters.received++;
  }

  malformed(host: BackplaneHost, e: unknown): void {
    this.counters.malformed++;
    host.log('warn', `backplane: ignored a message that could not be read: ${errorText(e)}`);
  }

  private changed(reason: string): void {
    if (this.closed) return;
    const up = this.up;
    if (up === this.wasUp) return;
    this.wasUp = up;
    if (up) {
      if (this.everUp) this.log('warn', 'Redis is reachable again; subscriptions restored');
      this.everUp = true;
    } else {
      this.counters.outages++;
      this.log('warn', `lost Redis (${reason}); sends to other processes are dropped until it returns`);
      for (const hub of this.hubs) hub.redisLost(reason);
    }
    const status: BackplaneStatus = up ? { up: true } : { up: false, reason };
    for (const l of this.statusListeners) {
      try {
        l(status);
      } catch (e) {
        this.log('warn', `a backplane status listener failed: ${errorText(e)}`);
      }
    }
  }
}

function positive(name: string, value: number | undefined, fallback: number): number {
  if (value === undefined) return fallback;
  if (typeof value !== 'number' || !Number.isFinite(value) || value <= 0) {
    throw new RangeError(`RedisBackplane option '${name}' must be a positive number, got ${String(value)}.`);
  }
  return value;
}

interface Pending {
  resolve(value: unknown): void;
  reject(error: Error): void;
  timer: Timer;
  connectionId: string;
  /** What is waited for, for the errors ("the client result 'Ask' of connection 'x'"). */
  what: string;
  /** A liveness check found no process holding the connection once already. */
  suspect: boolean;
}

/** One hub's channels on the shared Redis connections. */
class RedisHubBackplane implements HubBackplane {
  private readonly all: string;
  private readonly returns: string;
  private readonly connectionListeners = new Map<string, Listener>();
  private readonly pending = new Map<number, Pending>();
  private nextRequest = 0;
  private probe: Timer | undefined;
  private probing = false;
  private closed = false;

  constructor(
    private readonly bus: RedisBackplane,
    private readonly host: BackplaneHost,
    private readonly prefix: string,
  ) {
    this.all = `${prefix}:all`;
    this.returns = `${prefix}:return:${bus.serverId}`;
    bus.subscribe(this.all, this.onShared).catch((e: unknown) => host.log('warn', `backplane: subscribing ${this.all} failed: ${errorText(e)}`));
    bus.subscribe(this.returns, this.onReturn).catch((e: unknown) => host.log('warn', `backplane: subscribing ${this.returns} failed: ${errorText(e)}`));
  }

  private group(name: string): string {
    return `${this.prefix}:group:${name}`;
  }
  private connection(id: string): string {
    return `${this.prefix}:conn:${id}`;
  }
  private user(id: string): string {
    return `${this.prefix}:user:${id}`;
  }

  // ---- sends ----

  publish(target: Target, method: string, args: readonly unknown[], coalesceKey: string | undefined): void {
    if (this.closed) return;
    let bytes: Buffer;
    try {
      bytes = encodeSend(this.bus.serverId, target, method, args, coalesceKey);
    } catch (e) {
      this.host.log('warn', `backplane: send '${method}' not published: its arguments cannot be encoded: ${errorText(e)}`);
      return;
    }
    // One publish per send: a single group, user or connection has a channel of its own (only the
    // processes concerned hear it); anything wider goes on the hub's shared channel.
    let channel = this.all;
    if (target.kind === 'groups' && target.names.length === 1) channel = this.group(target.names[0]);
    else if (target.kind === 'users' && target.ids.length === 1) channel = this.user(target.ids[0]);
    else if (target.kind === 'connections' && target.ids.length === 1) channel = this.connection(target.ids[0]);
    void this.bus.publish(channel, bytes);
  }

  /** all, group and user channels: every process hears them, the sender skips its own. */
  private readonly onShared = (message: Buffer): void => {
    let m;
    try {
      m = decode(message);
    } catch (e) {
      this.bus.malformed(this.host, e);
      return;
    }
    if (m.kind !== Kind.Send) {
      this.bus.malformed(this.host, new Error(`unexpected message kind ${m.kind} on a shared channel`));
      return;
    }
    if (m.origin === this.bus.serverId) return;
    this.bus.received();
    this.deliver(m.target, m.method, m.args, m.coalesceKey);
  };

  private deliver(target: Target, method: string, args: unknown[], coalesceKey: string | undefined): void {
    this.host.deliver(target, new Outbound({ type: MessageType.Invocation, target: method, arguments: args }, coalesceKey));
  }

  // ---- connections, groups, users of this process ----

  connected(connectionId: string): Promise<void> {
    if (this.closed) return DONE;
    const listener: Listener = (message) => this.onConnection(connectionId, message);
    this.connectionListeners.set(connectionId, listener);
    return this.bus.bounded(this.bus.subscribe(this.connection(connectionId), listener), this.host, `connection ${connectionId}`);
  }

  disconnected(connectionId: string): void {
    const listener = this.connectionListeners.get(connectionId);
    if (!listener) return;
    this.connectionListeners.delete(connectionId);
    this.bus.unsubscribe(this.connection(connectionId), listener);
  }

  groupJoined(group: string): Promise<void> {
    if (this.closed) return DONE;
    return this.bus.bounded(this.bus.subscribe(this.group(group), this.onShared), this.host, `group '${group}'`);
  }

  groupLeft(group: string): void {
    if (!this.closed) this.bus.unsubscribe(this.group(group), this.onShared);
  }

  userJoined(userId: string): Promise<void> {
    if (this.closed) return DONE;
    return this.bus.bounded(this.bus.subscribe(this.user(userId), this.onShared), this.host, `user '${userId}'`);
  }

  userLeft(userId: string): void {
    if (!this.closed) this.bus.unsubscribe(this.user(userId), this.onShared);
  }

  /** A connection's own channel: sends to it, group changes and client results for it. */
  private onConnection(connectionId: string, message: Buffer): void {
    let m;
    try {
      m = decode(message);
    } catch (e) {
      this.bus.malformed(this.host, e);
      return;
    }
    this.bus.received();
    switch (m.kind) {
      case Kind.Send:
        this.deliver(m.target, m.method, m.args, m.coalesceKey);
        return;
      case Kind.Group: {
        const origin = m.origin;
        const requestId = m.requestId;
        this.host.groupLocal(m.connectionId, m.group, m.add).then(
          (found) => void this.bus.publish(`${this.prefix}:return:${origin}`, encodeAck(requestId, found)),
          // A local add never fails for Redis reasons (a slow subscription only delays it): acknowledge anyway.
          () => void this.bus.publish(`${this.prefix}:return:${origin}`, encodeAck(requestId, true)),
        );
        return;
      }
      case Kind.Invoke: {
        const to = `${this.prefix}:return:${m.origin}`;
        const requestId = m.requestId;
        this.host.invokeLocal(m.connectionId, m.method, m.args, m.timeoutMs).then(
          (result) => {
            let bytes: Buffer;
            try {
              bytes = encodeResult(requestId, undefined, result !== undefined, result);
            } catch (e) {
              bytes = encodeResult(requestId, `The client's result could not be encoded for the backplane: ${errorText(e)}`, false, undefined);
            }
            void this.bus.publish(to, bytes);
          },
          (e: unknown) => void this.bus.publish(to, encodeResult(requestId, errorText(e), false, undefined)),
        );
        return;
      }
      default:
        this.bus.malformed(this.host, new Error(`unexpected message kind ${m.kind} on connection ${connectionId}'s channel`));
    }
  }

  // ---- requests to other processes ----

  groupRemote(connectionId: string, group: string, add: boolean): Promise<void> {
    const what = `${add ? 'adding' : 'removing'} connection '${connectionId}' ${add ? 'to' : 'from'} group '${group}'`;
    if (this.closed || !this.bus.up) return Promise.reject(new Error(`Failed ${what}: the backplane has no Redis connection.`));
    const ms = this.bus.groupAckTimeoutMs;
    const bytes = encodeGroup(this.bus.serverId, this.nextRequest + 1, connectionId, group, add);
    return this.request('group', connectionId, what, bytes, ms, `No acknowledgement within ${ms} ms for ${what} (groupAckTimeoutMs).`).then(() => undefined);
  }

  invokeRemote(connectionId: string, method: string, args: readonly unknown[], timeoutMs: number): Promise<unknown> {
    const what = `the client result '${method}' of connection '${connectionId}'`;
    if (this.closed || !this.bus.up) return Promise.reject(new Error(`Cannot get ${what}: the backplane has no Redis connection.`));
    let bytes: Buffer;
    try {
      bytes = encodeInvoke(this.bus.serverId, this.nextRequest + 1, connectionId, method, args, timeoutMs);
    } catch (e) {
      return Promise.reject(new Error(`Cannot invoke '${method}': its arguments cannot be encoded for the backplane: ${errorText(e)}`));
    }
    return this.request('result', connectionId, what, bytes, timeoutMs, `The client did not answer '${method}' within ${timeoutMs} ms.`);
  }

  /**
   * Publishes a request (encoded with the id nextRequest + 1) on the connection's channel and waits
   * for its answer on this process's return channel. Nobody listening means no process holds the
   * connection: a client result then fails at once; a group change resolves (an unknown connection
   * is ignored, as in-process).
   */
  private request(kind: 'group' | 'result', connectionId: string, what: string, bytes: Buffer, timeoutMs: number, timeoutError: string): Promise<unknown> {
    const id = ++this.nextRequest;
    return new Promise<unknown>((resolve, reject) => {
      const timer = this.host.clock.setTimeout(() => this.settle(id, new Error(timeoutError)), timeoutMs);
      this.pending.set(id, { resolve, reject, timer, connectionId, what, suspect: false });
      this.armProbe();
      void this.bus.publish(this.connection(connectionId), bytes).then((receivers) => {
        if (!this.pending.has(id)) return;
        if (receivers === undefined) this.settle(id, new Error(`Failed ${what}: publishing to Redis failed.`));
        else if (receivers === 0) this.settle(id, kind === 'group' ? undefined : new Error(`Connection '${connectionId}' is not connected.`), false);
      });
    });
  }

  private settle(id: number, error: Error | undefined, value?: unknown): void {
    const p = this.pending.get(id);
    if (!p) return;
    this.pending.delete(id);
    p.timer.cancel();
    if (error) p.reject(error);
    else p.resolve(value);
    if (this.pending.size === 0 && this.probe) {
      this.probe.cancel();
      this.probe = undefined;
    }
  }

  private readonly onReturn = (message: Buffer): void => {
    let m;
    try {
      m = decode(message);
    } catch (e) {
      this.bus.malformed(this.host, e);
      return;
    }
    this.bus.received();
    if (m.kind === Kind.Ack) this.settle(m.requestId, undefined, m.found);
    else if (m.kind === Kind.Result) this.settle(m.requestId, m.error !== undefined ? new Error(m.error) : undefined, m.hasResult ? m.result : undefined);
    else this.bus.malformed(this.host, new Error(`unexpected message kind ${m.kind} on the return channel`));
  };

  /** While requests wait, checks that some process still holds each target connection. */
  private armProbe(): void {
    if (this.probe) return;
    this.probe = this.host.clock.setInterval(() => void this.checkLiveness(), this.bus.livenessIntervalMs);
  }

  private async checkLiveness(): Promise<void> {
    if (this.probing || this.pending.size === 0) return;
    this.probing = true;
    try {
      const channels = [...new Set([...this.pending.values()].map((p) => this.connection(p.connectionId)))];
      const counts = await this.bus.listeners(channels);
      if (!counts) return;
      for (const [id, p] of [...this.pending]) {
        if ((counts.get(this.connection(p.connectionId)) ?? 0) > 0) {
          p.suspect = false;
          continue;
        }
        // Gone at two checks in a row: an answer published just before the connection left has had
        // a whole interval to arrive.
        if (!p.suspect) {
          p.suspect = true;
          continue;
        }
        this.settle(id, new Error(`Connection '${p.connectionId}' is gone (no process holds it any more: it closed, or its process stopped) while waiting for ${p.what}.`));
      }
    } finally {
      this.probing = false;
    }
  }

  /** Answers cannot arrive while Redis is away (pub/sub keeps nothing): fail every waiting request now. */
  redisLost(reason: string): void {
    for (const [id, p] of [...this.pending]) {
      this.settle(id, new Error(`Lost Redis (${reason}) while waiting for ${p.what}.`));
    }
  }

  close(): void {
    if (this.closed) return;
    this.redisLost('the hub was shut down');
    this.closed = true;
    this.bus.detach(this);
    this.bus.unsubscribe(this.all, this.onShared);
    this.bus.unsubscribe(this.returns, this.onReturn);
    for (const [id, listener] of this.connectionListeners) this.bus.unsubscribe(this.connection(id), listener);
    this.connectionListeners.clear();
  }
}
