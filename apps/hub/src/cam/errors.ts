// Refusals of the CAM hub. The message reaches the client; the reason labels the metric.

import { RefusalReason } from '@cam/protocol';

/** The reasons of the protocol (StatesRefused.reason); the labels of cam_rejected_messages_total. */
export type RejectReason = RefusalReason;

export const REJECT_REASONS: readonly RejectReason[] = RefusalReason.options;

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
