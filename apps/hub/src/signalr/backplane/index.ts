// Backplanes for the generic SignalR server (README.md in this folder).
export type { Backplane, BackplaneHost, HubBackplane, Target } from './types';
export { RedisBackplane, type RedisBackplaneOptions, type BackplaneStats, type BackplaneStatus } from './redis';
