// Hub protocol messages as the library handles them internally (HubProtocol.md, message types 1-9).

export const MessageType = {
  Invocation: 1,
  StreamItem: 2,
  Completion: 3,
  StreamInvocation: 4,
  CancelInvocation: 5,
  Ping: 6,
  Close: 7,
  Ack: 8,
  Sequence: 9,
} as const;

export interface InvocationMessage {
  type: typeof MessageType.Invocation;
  invocationId?: string;
  target: string;
  arguments: unknown[];
  streamIds?: string[];
}
export interface StreamItemMessage {
  type: typeof MessageType.StreamItem;
  invocationId: string;
  item: unknown;
}
export interface CompletionMessage {
  type: typeof MessageType.Completion;
  invocationId: string;
  /** Set when the completion carries an error; `result` is then ignored. */
  error?: string;
  /** True when `result` is meaningful (a non-void completion), even if it is null or undefined. */
  hasResult: boolean;
  result?: unknown;
}
export interface StreamInvocationMessage {
  type: typeof MessageType.StreamInvocation;
  invocationId: string;
  target: string;
  arguments: unknown[];
  streamIds?: string[];
}
export interface CancelInvocationMessage {
  type: typeof MessageType.CancelInvocation;
  invocationId: string;
}
export interface PingMessage {
  type: typeof MessageType.Ping;
}
export interface CloseMessage {
  type: typeof MessageType.Close;
  error?: string;
  allowReconnect?: boolean;
}
export interface AckMessage {
  type: typeof MessageType.Ack;
  sequenceId: number;
}
export interface SequenceMessage {
  type: typeof MessageType.Sequence;
  sequenceId: number;
}

export type HubMessage =
  | InvocationMessage
  | StreamItemMessage
  | CompletionMessage
  | StreamInvocationMessage
  | CancelInvocationMessage
  | PingMessage
  | CloseMessage
  | AckMessage
  | SequenceMessage;

/** Messages that take a sequence number under stateful reconnect (the official clients' definition). */
export function isSequenced(message: HubMessage): boolean {
  return message.type >= MessageType.Invocation && message.type <= MessageType.CancelInvocation;
}
