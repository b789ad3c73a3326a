// Why the CAM hub refused an invocation: the label values of cam_rejected_messages_total, each
// present from the start (at 0). They are the protocol's refusal reasons (StatesRefused.reason),
// defined below the CAM hub, which refuses with them (cam/errors.ts), so the metrics need nothing
// of the CAM hub.
import { RefusalReason } from '@cam/protocol';

export type RejectReason = RefusalReason;

export const REJECT_REASONS: readonly RejectReason[] = RefusalReason.options;
