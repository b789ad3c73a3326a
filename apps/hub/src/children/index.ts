// The hub's child processes under `npm start`: embedded headless workers and the UAM services, each
// supervised (restarted when it exits, ended when the hub ends). Started from main.ts only.
export { renewBefore, supervise, type Supervised, type SupervisedOptions } from './supervised';
export { startEmbeddedWorkers, workerCountFromEnv, type EmbeddedWorkers, type EmbeddedWorkersOptions } from './workers';
export { startEmbeddedServices, type EmbeddedServicesOptions } from './services';
export { startEmbeddedVertiports, type EmbeddedVertiportsOptions } from './vertiports';
