// Refusals of the CAM hub. The message reaches the client; the reason labels the metric.

import type { RejectReason } from '../metrics/reject-reasons';

// The reasons are defined beside the metrics they label, so the metrics need nothing of the CAM hub.
export { REJECT_REASONS, type RejectReason } from '../metrics/reject-reasons';

/** Thrown by a CAM hub method: the client sees `message` (`<Topic>: <field>: <problem>`). */
export class CamError extends Error {
  constructor(
    readonly reason: RejectReason,
    message: string,
    /** The agents concerned, when the refusal is about some (refused states). */
    readonly agentIds?: readonly string[],
  ) {
    super(message);
    this.name = 'CamError';
  }
}
