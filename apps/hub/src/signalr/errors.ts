// Errors with a message meant for the client.
import { CloseEvents, type CloseEvent } from './close';

/** Thrown by a hub method: the client sees `message` in the Completion error. Any Error behaves the same. */
export class HubError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'HubError';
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
