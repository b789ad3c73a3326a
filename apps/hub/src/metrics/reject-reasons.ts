// Why the CAM hub refused an invocation: the label values of cam_rejected_messages_total, each
// present from the start (at 0). Defined below the CAM hub, which refuses with them (cam/errors.ts),
// so the metrics need nothing of the CAM hub.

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
