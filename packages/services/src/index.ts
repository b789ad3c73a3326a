// @cam/services: the convoy and search-and-rescue services, scenarios and the headless runner.
export * from './geometry/plane';
export * from './geometry/obstacles';
export * from './geometry/route';
export * from './geometry/visibility';
export * from './geometry/reroute';
export * from './sar/coverage';
export * from './sar/grid';
export * from './scenario/schema';
export * from './scenario/load';
export * from './services/bus';
export * from './services/zones';
export * from './services/convoy';
export * from './services/sar';
export { runScenario, type RunOptions, type RunResult } from './runner/inprocess';
export type { Report } from './runner/report';
export { LiveHost, type LiveHostOptions } from './live/host';
export { startServices, type RunningServices, type StartServicesOptions } from './live/services';
export { runLive, type LiveRunOptions } from './live/runner';
