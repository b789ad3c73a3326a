// Errors with a message meant for the client.
import { CloseEvents, type CloseEvent } from './close';

/** Thrown by a hub method: the client sees `message` in the Completion error. Any Error behaves the same. */
export class HubError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'HubError';
  }
}

/** A server limit refused a new connection (negotiate or a WebSocket): answered with `status` and this text. */
export class LimitError extends Error {
  constructor(
    readonly status: number,
    /** The option whose limit was reached. */
    readonly limit: string,
    message: string,
  ) {
    super(message);
    this.name = 'LimitError';
  }
}

/**
 * The peer broke the wire protocol or one of its limits; the connection is closed with this message
 * in the Close error, for the reason `event` (a protocol error unless said otherwise).
 */
export class ProtocolError extends Error {
  constructor(
    message: string,
    readonly event: CloseEvent = CloseEvents.ProtocolError,
  ) {
    super(message);
    this.name = 'ProtocolError';
  }
}
