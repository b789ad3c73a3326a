// Errors with a message meant for the client.

/** Thrown by a hub method: the client sees `message` in the Completion error. Any Error behaves the same. */
export class HubError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'HubError';
  }
}

/** The peer broke the wire protocol; the connection is closed with this message in the Close error. */
export class ProtocolError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'ProtocolError';
  }
}
