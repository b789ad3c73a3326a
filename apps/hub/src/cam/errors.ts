// Refusals of the CAM hub. The message reaches the client; the reason labels the metric.

export type RejectReason =
  | 'invalid'
  | 'no-hello'
  | 'protocol-version'
  | 'not-owner'
  | 'stale-epoch'
  | 'unknown-agent'
  | 'conflict';

export const REJECT_REASONS: readonly RejectReason[] = [
  'invalid',
  'no-hello',
  'protocol-version',
  'not-owner',
  'stale-epoch',
  'unknown-agent',
  'conflict',
];

/** Thrown by a CAM hub method: the client sees `message` (`<Topic>: <field>: <problem>`). */
export class CamError extends Error {
  constructor(
    readonly reason: RejectReason,
    message: string,
  ) {
    super(message);
    this.name = 'CamError';
  }
}
