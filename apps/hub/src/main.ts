// Entry point: `node --import tsx apps/hub/src/main.ts`. Reads PORT (default 8080), HOST (default
// 127.0.0.1: loopback only), the identity settings (CAM_AUTH_SECRET or the key file, CAM_AUTH_KEY_FILE,
// CAM_AUTH_JWKS, CAM_ANON_ROLES, CAM_ALLOWED_ORIGINS, CAM_METRICS_TOKEN: docs/security.md), CAM_DIAG,
// CAM_WORKERS (embedded headless workers, default 1; 0 for none), CAM_WORKER_CAPACITY,
// CAM_HANDOVER_GRACE_MS (default 3000) and CAM_SERVICES (1: run the convoy and SAR services as a
// child process; default 0 here, so tests that start a hub choose their services themselves;
// `npm start` sets 1, and `npx cam services --hub URL` runs them anywhere else), CAM_WIND (the
// world's wind as JSON, a WindSpec of @cam/protocol; its epoch defaults to the hub's start),
// CAM_SCENARIOS_DIR (what /api/scenarios lists and starts; default the repository's scenarios/), and
// CAM_REDIS_URL (keep the world in Redis and share it with other hub processes; CAM_REDIS_PREFIX,
// default `cam:`, for several worlds on one server); without it the world lives in this process.
// The children come from @cam/services through its package exports (see children/); each gets a
// token minted with the hub key (CAM_TOKEN), so they connect when anonymous connections are refused.
import { fileURLToPath } from 'node:url';
import { authFromEnv, type AuthFromEnv } from './auth/index';
import { startEmbeddedServices, startEmbeddedVertiports, startEmbeddedWorkers, workerCountFromEnv } from './children/index';
import { startHub } from './server';
import { windFromEnv } from './wind-env';
import { heldTtlFromEnv, quotaLimitsFromEnv, signalrLimitsFromEnv, type QuotaLimits } from './cam/quotas';
import { snapshotIntervalFromEnv } from './cam/snapshots';

function parsePort(raw: string | undefined): number {
  if (raw === undefined || raw === '') return 8080;
  const port = Number(raw);
  if (!Number.isInteger(port) || port < 0 || port > 65535) {
    console.error(`PORT must be an integer between 0 and 65535, got '${raw}'.`);
    process.exit(2);
  }
  return port;
}

function parseCount(name: string, raw: string | undefined, min: number, max: number): number | undefined {
  if (raw === undefined || raw === '') return undefined;
  const n = Number(raw);
  if (!Number.isInteger(n) || n < min || n > max) {
    console.error(`${name} must be an integer from ${min} to ${max}, got '${raw}'.`);
    process.exit(2);
  }
  return n;
}

let workerCount: number;
try {
  workerCount = workerCountFromEnv(process.env.CAM_WORKERS);
} catch (error) {
  console.error(`${(error as Error).message}.`);
  process.exit(2);
}
const servicesOn = parseCount('CAM_SERVICES', process.env.CAM_SERVICES, 0, 1) ?? 0;
const graceMs = parseCount('CAM_HANDOVER_GRACE_MS', process.env.CAM_HANDOVER_GRACE_MS, 0, 600_000);
const capacity = parseCount('CAM_WORKER_CAPACITY', process.env.CAM_WORKER_CAPACITY, 1, 100_000);
let world: ReturnType<typeof windFromEnv>;
try {
  world = windFromEnv(process.env.CAM_WIND, Date.now());
} catch (error) {
  console.error(`${(error as Error).message}.`);
  process.exit(2);
}

/**
 * Children's tokens live as long as a month and are minted again at every (re)start of a child; a child
 * still running a day before its token expires is started again with a fresh one (children/).
 */
const CHILD_TOKEN_TTL_S = 30 * 24 * 3600;

const host = process.env.HOST || '127.0.0.1';
let auth: AuthFromEnv;
try {
  auth = authFromEnv(process.env, host);
} catch (error) {
  console.error(`${(error as Error).message}.`);
  process.exit(2);
}

let quotas: QuotaLimits;
let heldTtlMs: number | undefined;
let signalrLimits: ReturnType<typeof signalrLimitsFromEnv>;
let snapshotIntervalMs: number | undefined;
try {
  snapshotIntervalMs = snapshotIntervalFromEnv(process.env.CAM_SNAPSHOT_INTERVAL_MS);
  quotas = quotaLimitsFromEnv(process.env);
  heldTtlMs = heldTtlFromEnv(process.env.CAM_HELD_TTL);
  signalrLimits = signalrLimitsFromEnv(process.env);
} catch (error) {
  console.error(`${(error as Error).message}.`);
  process.exit(2);
}

const redisUrl = process.env.CAM_REDIS_URL || undefined;
const redis = redisUrl
  ? { url: redisUrl, ...(process.env.CAM_REDIS_PREFIX ? { prefix: process.env.CAM_REDIS_PREFIX } : {}), log: (m: string) => console.log(`CAM hub: ${m}`) }
  : undefined;

let hub: Awaited<ReturnType<typeof startHub>>;
try {
  hub = await startHub({
    ...(redis ? { redis } : {}),
    cam: { quotas, ...(world ? { world } : {}), ...(snapshotIntervalMs !== undefined ? { snapshotIntervalMs } : {}) },
    signalr: signalrLimits,
    port: parsePort(process.env.PORT),
    host,
    auth: auth.options,
    diag: process.env.CAM_DIAG === '1',
    // Workers (embedded or started elsewhere) adopt the agents of owners that leave.
    handover: { ...(graceMs !== undefined ? { graceMs } : {}), ...(heldTtlMs !== undefined ? { heldTtlMs } : {}) },
    // Scenarios from the browser: the repository's scenarios/ (or CAM_SCENARIOS_DIR); with the embedded services on, runners use them.
    scenarios: { dir: process.env.CAM_SCENARIOS_DIR || fileURLToPath(new URL('../../../scenarios', import.meta.url)), externalServices: servicesOn === 1 },
  });
} catch (error) {
  // A configured Redis that cannot be reached is a setting to fix, not a crash.
  if (!(error instanceof Error) || !error.message.startsWith('CAM_REDIS_URL')) throw error;
  console.error(`${error.message}.`);
  process.exit(2);
}
console.log(`CAM hub listening on ${hub.url}${hub.redis ? ` (world in Redis, process ${hub.redis.processId})` : ''}`);
const anon = auth.options.anonymousRoles;
console.log(
  `CAM hub key: ${auth.keySource}${auth.keyCreated ? ' (generated)' : ''}; anonymous connections: ${anon ? anon.join(',') || 'no roles' : 'refused'}`,
);
// The embedded workers reach the hub over loopback, whatever interface it listens on.
const workers =
  workerCount > 0
    ? startEmbeddedWorkers({
        hubUrl: `http://127.0.0.1:${hub.port}`,
        count: workerCount,
        token: (id) => hub.mintToken(id, ['worker'], CHILD_TOKEN_TTL_S),
        tokenLifetimeMs: CHILD_TOKEN_TTL_S * 1000,
        ...(capacity !== undefined ? { capacity } : {}),
      })
    : undefined;
const services =
  servicesOn === 1
    ? startEmbeddedServices({
        hubUrl: `http://127.0.0.1:${hub.port}/hub`,
        token: () => hub.mintToken('cam-services', ['service'], CHILD_TOKEN_TTL_S),
        tokenLifetimeMs: CHILD_TOKEN_TTL_S * 1000,
      })
    : undefined;
// The vertiport service is a process of its own beside the convoy and SAR services.
const vertiports =
  servicesOn === 1
    ? startEmbeddedVertiports({ hubUrl: `http://127.0.0.1:${hub.port}/hub`, token: () => hub.mintToken('cam-vertiports', ['service'], CHILD_TOKEN_TTL_S) })
    : undefined;

let stopping = false;
async function shutdown(signal: string): Promise<void> {
  if (stopping) return;
  stopping = true;
  console.log(`CAM hub stopping (${signal})`);
  const force = setTimeout(() => process.exit(1), 5000);
  force.unref();
  await Promise.all([workers?.stop(), services?.stop(), vertiports?.stop()]);
  await hub.close();
  process.exit(0);
}
process.on('SIGINT', () => void shutdown('SIGINT'));
process.on('SIGTERM', () => void shutdown('SIGTERM'));
