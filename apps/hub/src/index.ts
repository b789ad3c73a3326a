export { startHub, type RunningHub, type StartHubOptions } from './server';
export * from './signalr/index';
export { DiagHub } from './diag/diag-hub';
