// @cam/sim: deterministic vehicle dynamics, controllers, the N-convoy model and AgentHost.
export * from './rng';
export * from './phi';
export * from './geodesy';
export * from './vehicles';
export * from './dynamics';
export * from './controllers';
export * from './route';
export * from './spatialHash';
export * from './conflicts';
export * from './resolution';
export * from './wind';
export * from './convoy';
export * from './convoySwarm';
export * from './waypointResume';
export * from './agentHost';
export { SpawnSpecSchema } from './validation';
