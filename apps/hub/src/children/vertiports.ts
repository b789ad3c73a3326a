import { TOKEN_ENV } from '@cam/services/auth';
import { vertiportsProcessArgs } from '@cam/services/processes';
import { supervise, type Supervised } from './supervised';

// The embedded vertiport service of `npm start` (with CAM_SERVICES=1): its own supervised child process,
// an ordinary client of the hub, started again after a pause if it exits.

export interface EmbeddedVertiportsOptions {
  /** The hub's /hub URL. */
  hubUrl: string;
  restartMs?: number;
  /** A token for each launch, given to the service as CAM_TOKEN. */
  token?: () => Promise<string>;
  log?: (message: string) => void;
}

export function startEmbeddedVertiports(options: EmbeddedVertiportsOptions): Supervised {
  const token = options.token;
  return supervise({
    name: 'embedded vertiport service',
    args: vertiportsProcessArgs({ hubUrl: options.hubUrl }),
    ...(token ? { env: async () => ({ [TOKEN_ENV]: await token() }) } : {}),
    ...(options.restartMs !== undefined ? { restartMs: options.restartMs } : {}),
    ...(options.log ? { log: options.log } : {}),
  });
}
