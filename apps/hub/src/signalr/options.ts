// Defaults for HubOptions. Each is documented here because clients and tests depend on them.
import { systemClock, type Clock } from './clock';
import type { Backplane } from './backplane/types';
import type { HubOptions } from './types';

export interface ResolvedHubOptions {
  /** 32 KiB, as ASP.NET Core. An oversized message closes the connection with an error naming this limit. */
  maximumReceiveMessageSize: number;
  /** 1, as ASP.NET Core. Further invocations wait in order (they do not fail). */
  maximumParallelInvocationsPerClient: number;
  /** 15 s to complete the handshake after the transport opened. */
  handshakeTimeoutMs: number;
  /** A Ping goes out when nothing else was sent for this long (15 s). */
  keepAliveIntervalMs: number;
  /** The connection is closed when nothing arrived from the client for this long (30 s). */
  clientTimeoutMs: number;
  /**
   * Per-connection outbound queue bound (4096). It counts messages without a coalesce key; distinct
   * coalesce keys are bounded separately at 8x this value. A connection whose queue overflows is closed
   * with an error naming the limit; coalescible messages never grow the queue for a key already queued.
   */
  maxQueuedMessages: number;
  /**
   * Per-connection outbound queue bound in bytes (16 MiB), counted as serialized and framed: a slow
   * receiver of large messages (snapshots) is closed naming this limit long before it costs the hub
   * memory. One message is always accepted into an empty queue, however large.
   */
  maxQueuedBytes: number;
  /** Open connections of the hub, from negotiate to close (10 000); negotiate past it gets 503. */
  maxConnections: number;
  /** Negotiated connections that opened no transport yet (1 000); they expire after connectTimeoutMs. */
  maxPendingNegotiates: number;
  /** The same per remote address (100); past it negotiate gets 429. */
  maxPendingNegotiatesPerAddress: number;
  /**
   * Stateful reconnect replay buffer (100 000 bytes, as the official clients). When it is full the
   * oldest unacknowledged message is dropped; a later reconnect that would need it fails with an error.
   */
  statefulReconnectBufferSize: number;
  /** How long a stateful-reconnect connection survives without a transport (30 s). */
  disconnectGraceMs: number;
  /**
   * How long a long poll is held before it returns empty (90 s: below the official clients' 100 s
   * request timeout). A long-polling connection with no poll outstanding for clientTimeoutMs is closed.
   */
  longPollTimeoutMs: number;
  /** A negotiated connection that opens no transport within this time is dropped (30 s). */
  connectTimeoutMs: number;
  /** Timeout for client results (SingleClientProxy.invoke) when the call gives none (30 s). */
  clientResultTimeoutMs: number;
  authenticate: HubOptions['authenticate'];
  /** Compares the user at negotiate and at transport connect (any accepted user passes by default). */
  sameUser: HubOptions['sameUser'];
  /** The browser origins allowed (every origin by default). */
  isOriginAllowed: HubOptions['isOriginAllowed'];
  onLimitRefused: HubOptions['onLimitRefused'];
  /** Reports coalesced messages and overflows of outbound queues (none by default). */
  onQueueEvent: HubOptions['onQueueEvent'];
  /** Every time reading and every timer of the hub goes through this (systemClock by default). */
  clock: Clock;
  /** The user identifier of a connection (a string user, else its string `sub`, by default). */
  userIdentifier: (user: unknown) => string | undefined;
  /** Carries the hub's traffic to other processes; none by default (everything stays in this process). */
  backplane: Backplane | undefined;
}

/** The default user identifier: a string user, else the string `sub` of an object user (a JWT subject). */
export function defaultUserIdentifier(user: unknown): string | undefined {
  if (typeof user === 'string') return user;
  if (typeof user === 'object' && user !== null) {
    const sub = (user as { sub?: unknown }).sub;
    if (typeof sub === 'string') return sub;
  }
  return undefined;
}

function backplaneOption(value: Backplane | null | undefined, fallback: Backplane | undefined): Backplane | undefined {
  if (value === null) return undefined;
  if (value === undefined) return fallback;
  if (typeof (value as Partial<Backplane>).attach !== 'function') {
    throw new TypeError(`Hub option 'backplane' must be a Backplane (an object with an attach function), or null.`);
  }
  return value;
}

export interface HubOptionsExtra {
  connectTimeoutMs?: number;
  clientResultTimeoutMs?: number;
}

function positive(name: string, value: number | undefined, fallback: number): number {
  if (value === undefined) return fallback;
  if (typeof value !== 'number' || !Number.isFinite(value) || value <= 0) {
    throw new RangeError(`Hub option '${name}' must be a positive number, got ${String(value)}.`);
  }
  return value;
}

function hook<T>(name: string, value: T | undefined): T | undefined {
  if (value !== undefined && typeof value !== 'function') {
    throw new TypeError(`Hub option '${name}' must be a function, got ${typeof value}.`);
  }
  return value;
}

function clockOption(value: Clock | undefined, fallback: Clock): Clock {
  if (value === undefined) return fallback;
  for (const member of ['now', 'setTimeout', 'setInterval'] as const) {
    if (typeof (value as Partial<Clock> | null)?.[member] !== 'function') {
      throw new TypeError(`Hub option 'clock' must be a Clock (now, setTimeout and setInterval functions); '${member}' is missing.`);
    }
  }
  return value;
}

/** `defaultClock` applies when the options name none (the server's clock). */
/** `defaultBackplane` applies when the options name none (the server's backplane). */
export function resolveOptions(
  o: HubOptions & HubOptionsExtra = {},
  defaultClock: Clock = systemClock,
  defaultBackplane?: Backplane,
): ResolvedHubOptions {
  return {
    maximumReceiveMessageSize: positive('maximumReceiveMessageSize', o.maximumReceiveMessageSize, 32 * 1024),
    maximumParallelInvocationsPerClient: positive(
      'maximumParallelInvocationsPerClient',
      o.maximumParallelInvocationsPerClient,
      1,
    ),
    handshakeTimeoutMs: positive('handshakeTimeoutMs', o.handshakeTimeoutMs, 15_000),
    keepAliveIntervalMs: positive('keepAliveIntervalMs', o.keepAliveIntervalMs, 15_000),
    clientTimeoutMs: positive('clientTimeoutMs', o.clientTimeoutMs, 30_000),
    maxQueuedMessages: positive('maxQueuedMessages', o.maxQueuedMessages, 4096),
    maxQueuedBytes: positive('maxQueuedBytes', o.maxQueuedBytes, 16 * 1024 * 1024),
    maxConnections: positive('maxConnections', o.maxConnections, 10_000),
    maxPendingNegotiates: positive('maxPendingNegotiates', o.maxPendingNegotiates, 1_000),
    maxPendingNegotiatesPerAddress: positive('maxPendingNegotiatesPerAddress', o.maxPendingNegotiatesPerAddress, 100),
    statefulReconnectBufferSize: positive('statefulReconnectBufferSize', o.statefulReconnectBufferSize, 100_000),
    disconnectGraceMs: positive('disconnectGraceMs', o.disconnectGraceMs, 30_000),
    longPollTimeoutMs: positive('longPollTimeoutMs', o.longPollTimeoutMs, 90_000),
    connectTimeoutMs: positive('connectTimeoutMs', o.connectTimeoutMs, 30_000),
    clientResultTimeoutMs: positive('clientResultTimeoutMs', o.clientResultTimeoutMs, 30_000),
    authenticate: o.authenticate,
    sameUser: hook('sameUser', o.sameUser),
    isOriginAllowed: hook('isOriginAllowed', o.isOriginAllowed),
    onQueueEvent: hook('onQueueEvent', o.onQueueEvent),
    onLimitRefused: hook('onLimitRefused', o.onLimitRefused),
    clock: clockOption(o.clock, defaultClock),
    userIdentifier: hook('userIdentifier', o.userIdentifier) ?? defaultUserIdentifier,
    backplane: backplaneOption(o.backplane, defaultBackplane),
  };
}
