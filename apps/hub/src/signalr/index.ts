// The generic SignalR server library.
export * from './types';
export { Hub } from './hub';
export { HubError } from './errors';
export { PreEncoded, ReceiptedResult, withReceipt, type Settled } from './pre-encoded';
export { SignalRServer, type SignalRServerOptions, type MiddlewareHost } from './signalr-server';
export type { HubOptionsExtra, ResolvedHubOptions } from './options';
export type { Logger } from './endpoint';
export { systemClock, ManualClock, type Clock, type Timer } from './clock';
export {
  CloseEvents,
  closeReason,
  closeEventOf,
  type CloseEvent,
  type CloseEventName,
  type CloseKind,
  type CloseReason,
} from './close';
