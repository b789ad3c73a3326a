import { TOKEN_ENV } from '@cam/services/auth';
import { servicesProcessArgs } from '@cam/services/processes';
import { renewBefore, supervise, type Supervised } from './supervised';

// The embedded convoy and SAR services of `npm start` (CAM_SERVICES=1): one supervised child process,
// an ordinary client of the hub, started again after a pause if it exits.

export interface EmbeddedServicesOptions {
  /** The hub's /hub URL, e.g. http://127.0.0.1:8080/hub. */
  hubUrl: string;
  /** Pause before an exited child is started again, ms (default 1000). */
  restartMs?: number;
  /** A token for each launch, given to the services as CAM_TOKEN. */
  token?: () => Promise<string>;
  /** How long each token is valid, ms: the services are started again before it expires (see workers.ts). */
  tokenLifetimeMs?: number;
  log?: (message: string) => void;
}

export function startEmbeddedServices(options: EmbeddedServicesOptions): Supervised {
  const token = options.token;
  return supervise({
    name: 'embedded services',
    args: servicesProcessArgs({ hubUrl: options.hubUrl }),
    ...(token ? { env: async () => ({ [TOKEN_ENV]: await token() }) } : {}),
    ...(options.restartMs !== undefined ? { restartMs: options.restartMs } : {}),
    ...(token && options.tokenLifetimeMs !== undefined ? { renewAfterMs: renewBefore(options.tokenLifetimeMs) } : {}),
    ...(options.log ? { log: options.log } : {}),
  });
}
