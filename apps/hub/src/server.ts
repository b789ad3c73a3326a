// The hub process: an express 5 app on one HTTP server, with SignalR hubs mapped on it, health,
// and the built web app. `mapHubs` is the one place where hubs are mapped.
import { randomBytes } from 'node:crypto';
import { existsSync } from 'node:fs';
import { createServer, type Server } from 'node:http';
import type { AddressInfo } from 'node:net';
import { fileURLToPath } from 'node:url';
import path from 'node:path';
import { DEFAULT_WORLD, type Role } from '@cam/protocol';
import express from 'express';
import { defaultAnonymousRoles, hubIdentity, metricsGuard, whoami, type HubAuthOptions } from './auth/index';
import { mountCamHub, type CamHub, type CamHubOptions, type LocalFanout } from './cam/index';
import { RedisWorld, type CamRedisOptions } from './cam/redis/setup';
import { DEFAULT_GRACE_MS, installHandover, type HandoverOptions, type WorkerHandover } from './cam/handover/index';
import { DiagHub } from './diag/diag-hub';
import type { Clock } from './signalr/clock';
import { SignalRServer } from './signalr/signalr-server';
import type { HubOptionsExtra } from './signalr/options';
import type { HubOptions } from './signalr/types';
import { scenarioRoutes } from './scenarios/routes';
import { ScenarioRuns } from './scenarios/runs';

export interface StartHubOptions {
  /** 0 picks a free port. Default 8080. */
  port?: number;
  /** Interface to listen on; default all interfaces (main.ts defaults to 127.0.0.1). */
  host?: string;
  /**
   * Identity: the hub key, JWKS, anonymous roles, allowed origins, metrics token (main.ts reads them
   * from the environment with authFromEnv). Default: a key of this process only (so no outside token
   * verifies), anonymous roles by host (pilot,operator on loopback, pilot otherwise), origins by port.
   */
  auth?: HubAuthOptions;
  /** Map the diagnostics hub at /diag. Default: env CAM_DIAG=1. */
  diag?: boolean;
  /** SignalR limits and timings for the mapped hubs (tests shorten timeouts here). */
  signalr?: HubOptions & HubOptionsExtra;
  /** Folder of the built web app; default apps/web/dist. Served at / when it exists. */
  webRoot?: string;
  /** The CAM hub at /hub: world, registry store, metrics. */
  cam?: CamHubOptions;
  /**
   * Keep the world in Redis and deliver across hub processes (CAM_REDIS_URL): the Redis store and
   * fan-out replace the memory ones; /healthz answers 503 while Redis is unreachable.
   */
  redis?: CamRedisOptions;
  /**
   * Hand the agents of an owner that left to headless workers (and back to a tab that returns).
   * Off by default: then an owner's agents leave with it (reason owner-left). `npm start` turns it on.
   */
  handover?: boolean | HandoverOptions;
  /**
   * Time for the CAM hub: hub times, state times, hand-over grace periods and retries. The system
   * clock by default; `cam.clock` and `handover.clock`, when given, win for their part.
   */
  clock?: Clock;
  /**
   * Scenarios from the browser (/api/scenarios): the folder listed, and whether runners leave the
   * services to the hub's embedded ones. Off when absent.
   */
  scenarios?: { dir: string; externalServices: boolean };
}

export interface RunningHub {
  port: number;
  /** The Redis part of this process, with CAM_REDIS_URL. */
  redis?: RedisWorld;
  url: string;
  signalr: SignalRServer;
  app: express.Express;
  /** The CAM hub (registry, fan-out, ownership, metrics). */
  cam: CamHub;
  /** The worker hand-over, when enabled. */
  handover?: WorkerHandover;
  /** Mints a token with this hub's key (for its embedded worker and services). */
  mintToken(sub: string, roles: readonly Role[], ttlSeconds: number): Promise<string>;
  /** Scenarios started from the browser, when `scenarios` was given. */
  scenarioRuns?: ScenarioRuns;
  close(): Promise<void>;
}

const DEFAULT_WEB_ROOT = fileURLToPath(new URL('../../web/dist', import.meta.url));

/** Every hub of the process is mapped here. */
function mapHubs(signalr: SignalRServer, app: express.Express, options: StartHubOptions, identity: HubOptions, redis: RedisWorld | undefined): CamHub {
  const handover = handoverOptions(options);
  const common = { ...identity, ...options.signalr };
  // With hand-over, a stateful reconnect must come back within the grace period to keep its agents.
  const hubOptions = handover ? { disconnectGraceMs: Math.max(1, handover.graceMs ?? DEFAULT_GRACE_MS), ...common } : common;
  // One clock for the SignalR layer's timeouts and the CAM hub's (an explicit signalr.clock wins).
  const timed = options.clock ? { clock: options.clock, ...hubOptions } : hubOptions;
  const shared = redis ? { store: redis.store, fanout: (local: LocalFanout) => redis.makeFanout(local) } : {};
  const cam = mountCamHub(signalr, app, { hubOptions: timed, ...(options.clock ? { clock: options.clock } : {}), ...options.cam, ...shared });
  if (redis) redis.registerMetrics(cam.metrics.registry);
  if (options.diag ?? process.env.CAM_DIAG === '1') {
    signalr.mapHub('/diag', new DiagHub(), common);
  }
  return cam;
}

function handoverOptions(options: StartHubOptions): HandoverOptions | undefined {
  if (!options.handover) return undefined;
  const clock = options.clock ? { clock: options.clock } : {};
  return options.handover === true ? clock : { ...clock, ...options.handover };
}

function serveWebApp(app: express.Express, root: string): void {
  if (!existsSync(path.join(root, 'index.html'))) return;
  app.use(express.static(root, { index: 'index.html' }));
  // Client-side routes fall back to index.html; API paths were matched before this.
  app.use((req, res, next) => {
    if ((req.method === 'GET' || req.method === 'HEAD') && req.accepts('html')) {
      res.sendFile(path.join(root, 'index.html'));
      return;
    }
    next();
  });
}

export async function startHub(options: StartHubOptions = {}): Promise<RunningHub> {
  const app = express();
  app.disable('x-powered-by');
  const httpServer: Server = createServer(app);
  const signalr = new SignalRServer(app, httpServer);
  let ready = false;
  const redis = options.redis ? await RedisWorld.connect(options.cam?.world ?? DEFAULT_WORLD, options.redis, options.cam?.clock ?? options.clock) : undefined;

  app.get('/healthz', (_req, res) => {
    if (!ready) {
      res.status(503).json({ status: 'starting' });
      return;
    }
    const link = redis?.health();
    if (link && !link.ok) {
      res.status(503).json({ status: 'degraded', reason: link.reason });
      return;
    }
    res.json({ status: 'ok' });
  });
  let actualPort = options.port ?? 8080;
  const auth: HubAuthOptions = options.auth ?? { secret: randomBytes(32), anonymousRoles: defaultAnonymousRoles(options.host) };
  const identity = hubIdentity(auth, { host: options.host, port: () => actualPort });
  app.get('/whoami', whoami(identity.authenticate, identity.isOriginAllowed));
  // Before the CAM hub maps /metrics, so the guard runs first.
  if (auth.metricsToken) app.use('/metrics', metricsGuard(auth.metricsToken));
  const cam = mapHubs(signalr, app, options, identity.hubOptions, redis);
  await redis?.listen();
  const handoverConfig = handoverOptions(options);
  const handover = handoverConfig ? installHandover(cam, handoverConfig) : undefined;
  const scenarioRuns = options.scenarios
    ? new ScenarioRuns({
        dir: options.scenarios.dir,
        externalServices: options.scenarios.externalServices,
        hubUrl: () => `http://127.0.0.1:${actualPort}`,
        token: (sub) => identity.mint(sub, ['service'], 24 * 3600),
        log: (m) => console.log(m),
      })
    : undefined;
  if (options.scenarios && scenarioRuns) app.use(scenarioRoutes({ dir: options.scenarios.dir, runs: scenarioRuns, authenticate: identity.authenticate, isOriginAllowed: identity.isOriginAllowed }));
  // After the hand-over policy is in place: agents of a stopped process go through it.
  redis?.startReaper(cam.ownership);
  serveWebApp(app, options.webRoot ?? DEFAULT_WEB_ROOT);

  const port = options.port ?? 8080;
  await new Promise<void>((resolve, reject) => {
    httpServer.once('error', reject);
    httpServer.listen(port, options.host, () => {
      httpServer.off('error', reject);
      resolve();
    });
  });
  ready = true;
  const actual = (httpServer.address() as AddressInfo).port;
  actualPort = actual;
  const shownHost =
    !options.host || options.host === '0.0.0.0' || options.host === '::' ? 'localhost' : options.host;
  const url = `http://${shownHost.includes(':') ? `[${shownHost}]` : shownHost}:${actual}`;

  let closing: Promise<void> | undefined;
  return {
    port: actual,
    url,
    signalr,
    app,
    cam,
    ...(redis ? { redis } : {}),
    ...(handover ? { handover } : {}),
    mintToken: identity.mint,
    ...(scenarioRuns ? { scenarioRuns } : {}),
    close() {
      closing ??= (async () => {
        ready = false;
        await scenarioRuns?.stopAll();
        handover?.dispose();
        await signalr.close();
        await new Promise<void>((resolve) => {
          httpServer.close(() => resolve());
          httpServer.closeAllConnections();
        });
        await redis?.close();
      })();
      return closing;
    },
  };
}
