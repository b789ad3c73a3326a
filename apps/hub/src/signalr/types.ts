// Public API of the generic SignalR server library. It knows nothing of agents or topics.
// Apps declare hubs with these types and map them on a SignalRServer (see signalr-server.ts).
import type { Clock } from './clock';
import type { CloseReason } from './close';

/** What a hub method may return: a value, a promise of one, or (for a server-to-client stream) an async iterable. */
export type HubResult = unknown;

/** Per-connection information available to hub methods and lifecycle hooks. */
export interface HubCallerContext {
  readonly connectionId: string;
  /** What the authenticate hook returned for this connection (undefined when no hook is set). */
  readonly user: unknown;
  /** Free per-connection storage for the app; lives as long as the connection. */
  readonly items: Map<string, unknown>;
  /** Name of the negotiated hub protocol: 'json' or 'messagepack'. */
  readonly protocol: string;
  /** Name of the transport: 'WebSockets', 'ServerSentEvents' or 'LongPolling'. */
  readonly transport: string;
  /** Closes the connection from the server side (sends Close with the optional error). */
  abort(error?: string): void;
}

export interface SendOptions {
  /**
   * For state-like messages: when the receiver's queue already holds a message with the same key,
   * the newer one replaces it in place instead of being appended (so a slow receiver gets the newest
   * value, never a backlog).
   */
  coalesceKey?: string;
  /**
   * Sends to one connection only: told once whether the message was handed to the transport (true)
   * or dropped (false: the connection closed, or no connection has that id), so a sender can keep
   * what it has for a slow receiver and send the newest when the previous message left. A message
   * for a connection on another process counts as handed on once published to the backplane.
   */
  settled?: (sent: boolean) => void;
}

/** A target of sends. `send` never waits for a slow receiver: it enqueues and returns. */
export interface ClientProxy {
  send(method: string, args: unknown[], options?: SendOptions): void;
}

/** A single connection as a target: it can also be asked for a client result. */
export interface SingleClientProxy extends ClientProxy {
  /** Invokes a client method that returns a result; rejects on the client's error or on timeout/disconnect. */
  invoke(method: string, args: unknown[], options?: { timeoutMs?: number }): Promise<unknown>;
}

/**
 * Send targets. With a backplane (HubOptions.backplane) each reaches the connections of every
 * process; without one, those of this process.
 */
export interface HubClients {
  readonly all: ClientProxy;
  allExcept(connectionIds: readonly string[]): ClientProxy;
  client(connectionId: string): SingleClientProxy;
  clients(connectionIds: readonly string[]): ClientProxy;
  group(name: string): ClientProxy;
  groups(names: readonly string[]): ClientProxy;
  groupExcept(name: string, connectionIds: readonly string[]): ClientProxy;
  /** Every connection whose user identifier (HubOptions.userIdentifier) is `userId`. */
  user(userId: string): ClientProxy;
  users(userIds: readonly string[]): ClientProxy;
}

/** Clients as seen from inside an invocation: adds caller / others. */
export interface HubCallerClients extends HubClients {
  readonly caller: SingleClientProxy;
  readonly others: ClientProxy;
  othersInGroup(name: string): ClientProxy;
}

/**
 * Group membership. A connection of this process joins or leaves at once (the membership holds when
 * `add` returns); the promise resolves when the change is in force everywhere: with a backplane, once
 * this process listens to the group's channel, or once the process holding a remote connection
 * acknowledged it. It rejects, naming the limit, when that acknowledgement does not come in time.
 * An unknown connection is ignored. A rejection that nobody awaits is logged, never unhandled.
 */
export interface GroupManager {
  add(connectionId: string, group: string): Promise<void>;
  remove(connectionId: string, group: string): Promise<void>;
}

/** What a hub method receives as `this`, in class hubs and object hubs alike. */
export interface HubInvocationContext {
  readonly context: HubCallerContext;
  readonly clients: HubCallerClients;
  readonly groups: GroupManager;
  /** Aborted when the client cancels a stream invocation or the connection closes. */
  readonly signal: AbortSignal;
}

/** Access to a hub from outside any invocation (timers, other hubs, the app). */
export interface HubContext {
  readonly clients: HubClients;
  readonly groups: GroupManager;
  /** Ids of the connections currently on this hub (in this process). */
  connectionIds(): string[];
  /** Closes one connection from the server. */
  abort(connectionId: string, error?: string): void;
}

/**
 * A hub method. Client-to-server stream arguments arrive as AsyncIterable<unknown>.
 * Throwing an Error (or a HubError) answers the invocation with a Completion carrying its message.
 */
// `never[]` accepts methods with any parameter types (parameters are contravariant) without `any`.
export type HubMethod = (this: HubInvocationContext, ...args: never[]) => HubResult;

/** A hub declared as an object of methods plus optional lifecycle hooks. */
export interface HubDefinition {
  methods: Record<string, HubMethod>;
  onConnected?(this: HubInvocationContext): void | Promise<void>;
  /** `error` carries the reason's message, if any; `reason` says why the connection ended (CloseEvents). */
  onDisconnected?(this: HubInvocationContext, error: Error | undefined, reason: CloseReason): void | Promise<void>;
}

/**
 * Something the outbound queue of one connection did to a message the app sent (HubOptions.onQueueEvent).
 * The library's own messages (pings, acks) are not reported.
 */
export interface QueueEvent {
  readonly connectionId: string;
  /**
   * `coalesced`: a queued message was replaced by a newer one with the same coalesce key, so the older
   * one is never sent. `overflow`: the queue passed its bound (maxQueuedMessages); the connection is
   * being closed, once per connection.
   */
  readonly kind: 'coalesced' | 'overflow';
}

/** Limits and timings, each with a default (options.ts has the values; README.md explains them). */
export interface HubOptions {
  maximumReceiveMessageSize?: number;
  maximumParallelInvocationsPerClient?: number;
  handshakeTimeoutMs?: number;
  keepAliveIntervalMs?: number;
  clientTimeoutMs?: number;
  /** Bound on queued outbound messages per connection; README.md says what happens when it fills. */
  maxQueuedMessages?: number;
  /** Bound on queued outbound bytes per connection (serialized, framed). */
  maxQueuedBytes?: number;
  /** Open connections of the hub; negotiate (or a WebSocket without one) past it gets 503. */
  maxConnections?: number;
  /** Negotiated connections without a transport yet, in total (503 past it) and per remote address (429). */
  maxPendingNegotiates?: number;
  maxPendingNegotiatesPerAddress?: number;
  /** Called with the option's name when one of these limits refuses a connection or closes one (maxQueuedBytes). */
  onLimitRefused?(limit: string): void;
  /** Stateful reconnect: bytes kept for replay per connection. */
  statefulReconnectBufferSize?: number;
  /** How long a stateful-reconnect connection may stay without a transport before it is closed. */
  disconnectGraceMs?: number;
  /**
   * Called synchronously, inside the send, for every QueueEvent. It runs on the hot path of a slow
   * receiver: keep it cheap (count, do not log). The event objects are frozen and reused per
   * connection and kind, so reporting allocates nothing; an exception is logged and ignored.
   */
  onQueueEvent?(event: QueueEvent): void;
  /** Long polling: how long a poll is held open; idle connections are cleaned up after some polls go missing. */
  longPollTimeoutMs?: number;
  /**
   * Authentication hook: receives the bearer token (from `Authorization: Bearer` or `access_token`)
   * and the request; returns the user (any value) or throws/returns false to refuse with 401.
   */
  authenticate?(token: string | undefined, req: import('node:http').IncomingMessage): unknown | Promise<unknown>;
  /**
   * Where the hub reads the time and arms its timers (keep-alive, timeouts, grace periods, long-poll
   * holds). Default: the SignalRServer's clock, itself `systemClock` unless given. Tests pass a ManualClock.
   */
  clock?: Clock;
  /**
   * Called at every transport connect (WebSocket, Server-Sent Events, first long poll) of a negotiated
   * connection with what authenticate returned at negotiate and what it returns now (the hook runs
   * again on that request); false refuses the transport with 403. Without it, any accepted user passes.
   */
  sameUser?(atNegotiate: unknown, atConnect: unknown): boolean;
  /**
   * Browser origins allowed to use the hub: a request whose Origin header it refuses gets no CORS
   * grant, and 403 (a WebSocket upgrade included). Requests without an Origin always pass. Without
   * it, every origin is allowed.
   */
  isOriginAllowed?(origin: string, req: import('node:http').IncomingMessage): boolean;
  /**
   * The user identifier of a connection, from what authenticate returned, for `clients.user(id)`.
   * Default: the user itself when it is a string, else its string `sub` field (a JWT subject), else none.
   */
  userIdentifier?(user: unknown): string | undefined;
  /**
   * Carries sends, group changes and client results to the hub's connections on other processes
   * (backplane/README in the source). Default: the SignalRServer's (`SignalRServerOptions.backplane`);
   * `null` keeps this hub in-process even when the server has one.
   */
  backplane?: import('./backplane/types').Backplane | null;
}
