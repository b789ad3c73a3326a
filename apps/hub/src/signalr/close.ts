// Why a connection ended, as a value the app can branch on. The human text (what a Close message
// carries to the client) stays next to it, for logs and for people; code never has to parse it.
//
// Each reason has a name, a kind (the string apps switch on) and a numeric code: the standard
// WebSocket close code where one means the same thing (1000, 1001, 1002, 1006, 1009, 1011), else one
// of 4000-4099. The codes are for logs, metrics and transports that carry a number; the WebSocket
// close frame itself stays 1000 after a SignalR Close message, because the official clients report
// any other code as an error of their own.

/** Every way a connection ends, by name. */
export const CloseEvents = {
  /** The client ended it: a Close message (its stop(); `message` is the error it gave, if any), or a DELETE. */
  ClientClosed: { kind: 'clientClosed', code: 1000 },
  /** The server is shutting down; the client was told it may reconnect. */
  ServerShutdown: { kind: 'serverShutdown', code: 1001 },
  /** The client broke the hub protocol (a malformed message, an invalid Sequence id). */
  ProtocolError: { kind: 'protocolError', code: 1002 },
  /** The transport dropped without a clean close, and no stateful reconnect keeps the connection. */
  TransportLost: { kind: 'transportLost', code: 1006 },
  /** A message exceeded maximumReceiveMessageSize. */
  MessageTooLarge: { kind: 'messageTooLarge', code: 1009 },
  /** The server failed while handling the connection (an internal error, a failing onConnected). */
  ServerError: { kind: 'serverError', code: 1011 },
  /** The transport ended cleanly without a Close message (WebSocket close frame, DELETE, SSE stream ended). */
  TransportClosed: { kind: 'transportClosed', code: 4000 },
  /** The app closed the connection (HubCallerContext.abort, HubContext.abort). */
  Aborted: { kind: 'aborted', code: 4001 },
  /** The handshake request was invalid or asked for a protocol or version the server does not speak. */
  HandshakeFailed: { kind: 'handshakeFailed', code: 4002 },
  /** No handshake within handshakeTimeoutMs after the transport opened. */
  HandshakeTimeout: { kind: 'handshakeTimeout', code: 4003 },
  /** Negotiated, but no transport opened within connectTimeoutMs. */
  ConnectTimeout: { kind: 'connectTimeout', code: 4004 },
  /** Nothing received for clientTimeoutMs (for long polling: no poll outstanding for that long). */
  ClientTimeout: { kind: 'clientTimeout', code: 4005 },
  /** Stateful reconnect: the client did not come back within disconnectGraceMs. */
  ReconnectExpired: { kind: 'reconnectExpired', code: 4006 },
  /** Stateful reconnect: the replay needed messages the full replay buffer had dropped. */
  ReconnectBufferExceeded: { kind: 'reconnectBufferExceeded', code: 4007 },
  /** The outbound queue of a slow receiver passed its bound (maxQueuedMessages). */
  QueueOverflow: { kind: 'queueOverflow', code: 4008 },
  /** The client sent more than the server would hold unprocessed (queued invocations, unread stream items). */
  InboundOverflow: { kind: 'inboundOverflow', code: 4009 },
} as const;

export type CloseEventName = keyof typeof CloseEvents;
export type CloseEvent = (typeof CloseEvents)[CloseEventName];
/** 'clientClosed' | 'transportLost' | 'reconnectExpired' | ... */
export type CloseKind = CloseEvent['kind'];

/** Why one connection ended. */
export interface CloseReason {
  readonly kind: CloseKind;
  readonly code: number;
  /** The human text: the error of the Close message sent to (or received from) the client, if any. */
  readonly message: string | undefined;
}

/** A CloseReason of the given event, with its human text. */
export function closeReason(event: CloseEvent, message?: string): CloseReason {
  return Object.freeze({ kind: event.kind, code: event.code, message });
}

/** The CloseEvent of a kind (for its code). */
export function closeEventOf(kind: CloseKind): CloseEvent {
  return BY_KIND.get(kind)!;
}
const BY_KIND = new Map<CloseKind, CloseEvent>(Object.values(CloseEvents).map((e) => [e.kind, e]));
