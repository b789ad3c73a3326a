export { CamClient } from './client';
export type { CamClientOptions, CamLogLevel, CamProtocol, CamStatus, CamTransport } from './options';
export { estimateClock, measureClock, type ClockEstimate, type ClockSample } from './clock';
export { StateBatcher, MAX_BATCH, MAX_UNCONFIRMED, type BatcherFlowControl } from './batcher';
export { AgentLink, LINK_TOPICS, snapshotAge, type AgentLinkOptions, type LinkedHost, type SteppedHost } from './agentLink';
export { hostWind, type HostWind } from './worldWind';
export { StateFrames, type StateFrame } from './frames';
