// How to run this package's long-running programs as child processes: the node arguments of a
// headless worker and of the convoy and SAR services. A supervisor (the hub's `npm start`) takes
// them from here, through the package's exports, so it never names a file inside this package.
// Nothing here imports the services themselves: a parent that only spawns stays light.
import { fileURLToPath } from 'node:url';

/** The headless worker's entry (TypeScript, run with the tsx loader). */
export const WORKER_MAIN = fileURLToPath(new URL('./worker/main.ts', import.meta.url));
/** The `cam` command (it registers the TypeScript loader itself). */
export const CLI_MAIN = fileURLToPath(new URL('../bin/cam.mjs', import.meta.url));

export interface WorkerProcessOptions {
  /** The hub's base URL (http://host:port) or its /hub URL. */
  hubUrl: string;
  /** The worker's ownerId. */
  id?: string;
  /** Agents it will adopt (default: the worker's own, 1000). */
  capacity?: number;
}

/** Node arguments that run one headless worker until SIGTERM. */
export function workerProcessArgs(options: WorkerProcessOptions): string[] {
  const args = ['--import', 'tsx', WORKER_MAIN, '--hub', options.hubUrl];
  if (options.id !== undefined) args.push('--id', options.id);
  if (options.capacity !== undefined) args.push('--capacity', String(options.capacity));
  return args;
}

/** Node arguments that run the convoy and SAR services against a hub until SIGTERM. */
export function servicesProcessArgs(options: { hubUrl: string }): string[] {
  return [CLI_MAIN, 'services', '--hub', options.hubUrl];
}

/** Node arguments that run the vertiport service against a hub until SIGTERM. */
export function vertiportsProcessArgs(options: { hubUrl: string }): string[] {
  return [CLI_MAIN, 'vertiports', '--hub', options.hubUrl];
}
