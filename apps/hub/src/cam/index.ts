import type { Express } from 'express';
import { DEFAULT_WORLD, type WorldDescription } from '@cam/protocol';
import type { Clock } from '../signalr/clock';
import type { HubContext, HubDefinition, HubOptions } from '../signalr/types';
import { CamMetrics } from '../metrics';
import { createCamHub, type CamConnectionInfo } from './hub';
import { LocalFanout } from './local-fanout';
import type { Fanout } from './fanout';
import { MemoryWorldStore } from './memory-store';
import { OwnershipService, removeOnOwnerLeft } from './ownership';
import type { WorldStore } from './store';
import { DEFAULT_QUOTAS, QUOTA_ENV, Quotas, type QuotaLimits } from './quotas';
import { systemClock } from '../signalr/clock';
import { DEFAULT_SNAPSHOT_INTERVAL_MS, SNAPSHOTS_IN_FLIGHT, SnapshotCache, snapshotBuilder } from './snapshots';

// Maps the CAM hub at /hub and the metrics at /metrics on a running SignalR server.

export * from './errors';
export * from './fanout';
export * from './hub';
export * from './local-fanout';
export * from './memory-store';
export * from './leases';
export * from './redis-store';
export * from './redis-fanout';
export { RedisWorld, newProcessId, type CamRedisOptions } from './redis/setup';
export * from './quotas';
export * from './ownership';
export * from './permissions';
export * from './owner-token';
export * from './rules';
export * from './session';
export * from './store';
export * from './subscriptions';
export * from './handles';
export * from './interest';
export * from './spatial-index';
export * from './snapshots';
export { CamMetrics } from '../metrics';

export const CAM_MAX_MESSAGE_BYTES = 1024 * 1024;

/** The part of the SignalR server the CAM hub needs. */
export interface HubHost {
  mapHub(path: string, hub: HubDefinition, options?: HubOptions): HubContext;
}

export interface CamHubOptions {
  path?: string;
  world?: WorldDescription;
  store?: WorldStore;
  metrics?: CamMetrics;
  /** SignalR limits for the CAM hub (message size, queue bound, ...). */
  hubOptions?: HubOptions;
  /** Hub time for the hub and its default store (a test clock in unit tests); the system clock by default. */
  clock?: Clock;
  /** Per owner, principal and connection limits (quotas.ts: defaults and environment variables). */
  quotas?: Partial<QuotaLimits>;
  /** Delivery built around this process's LocalFanout (several processes: RedisFanout); the LocalFanout alone by default. */
  fanout?: (local: LocalFanout) => Fanout;
  /**
   * Least time between the starts of two full-world snapshot builds, shared by every caller waiting
   * (snapshots.ts; CAM_SNAPSHOT_INTERVAL_MS). Default 200 ms on the system clock; with a `clock` of
   * its own (a test clock) 0, as paced callers would wait for that clock to move.
   */
  snapshotIntervalMs?: number;
}

export interface CamHub {
  readonly context: HubContext;
  readonly store: WorldStore;
  /** Delivery to subscribers wherever they are connected. */
  readonly fanout: Fanout;
  /** Delivery to the subscribers of this process. */
  readonly localFanout: LocalFanout;
  readonly ownership: OwnershipService;
  readonly metrics: CamMetrics;
  readonly quotas: Quotas;
  readonly snapshots: SnapshotCache;
}

/** Reads `?v=` from the request URL, so a client of another protocol version is turned away at once. */
function connectionInfo(req: import('node:http').IncomingMessage): CamConnectionInfo {
  const query = new URL(req.url ?? '/', 'http://hub').searchParams;
  const v = query.get('v');
  const remoteAddress = req.socket?.remoteAddress;
  return { ...(v === null ? {} : { queryVersion: v }), ...(remoteAddress ? { remoteAddress } : {}) };
}

export function mountCamHub(signalr: HubHost, app: Express, options: CamHubOptions = {}): CamHub {
  const metrics = options.metrics ?? new CamMetrics();
  const store = options.store ?? new MemoryWorldStore(options.world ?? DEFAULT_WORLD, options.clock);
  let context: HubContext | undefined;
  const hubContext = () => {
    if (!context) throw new Error('CAM hub used before it was mapped');
    return context;
  };
  const localFanout = new LocalFanout(hubContext, metrics, options.clock ? { clock: options.clock } : {});
  const fanout = options.fanout ? options.fanout(localFanout) : localFanout;
  const ownership = new OwnershipService(store, fanout, removeOnOwnerLeft, { changed: (event) => metrics.handover(event.reason) });
  metrics.countAgentsFrom(store);
  const quotas = new Quotas({ ...DEFAULT_QUOTAS, ...options.quotas }, options.clock ?? systemClock, metrics);
  metrics.knowQuotas([...Object.values(QUOTA_ENV), SNAPSHOTS_IN_FLIGHT, 'maxQueuedBytes', 'maxConnections', 'maxPendingNegotiates', 'maxPendingNegotiatesPerAddress']);
  const userAuthenticate = options.hubOptions?.authenticate;
  const clock = options.clock ?? systemClock;
  const interval = options.snapshotIntervalMs ?? (options.clock ? 0 : DEFAULT_SNAPSHOT_INTERVAL_MS);
  const build = snapshotBuilder(store, () => clock.now(), localFanout.handles);
  const snapshots = new SnapshotCache(() => build(), clock, interval);
  const definition = createCamHub({
    store,
    fanout,
    ownership,
    metrics,
    quotas,
    handles: localFanout.handles,
    snapshots,
    buildSnapshot: build,
    trustUnauthenticated: userAuthenticate === undefined,
    ...(options.clock ? { clock: options.clock } : {}),
  });
  const userQueueEvent = options.hubOptions?.onQueueEvent;
  context = signalr.mapHub(options.path ?? '/hub', definition, {
    // State batches are the point of PublishStates: allow 1 MiB messages (about 4,000 states in JSON).
    maximumReceiveMessageSize: CAM_MAX_MESSAGE_BYTES,
    ...options.hubOptions,
    authenticate: async (token, req) => {
      const user = userAuthenticate ? await userAuthenticate(token, req) : undefined;
      if (user === false) return false;
      return { ...connectionInfo(req), user } satisfies CamConnectionInfo & { user: unknown };
    },
    onLimitRefused: (limit) => {
      metrics.quotaRefused(limit);
      options.hubOptions?.onLimitRefused?.(limit);
    },
    onQueueEvent: userQueueEvent
      ? (event) => {
          metrics.queueEvent(event);
          userQueueEvent(event);
        }
      : metrics.queueEvent,
  });
  app.get('/metrics', metrics.handler());
  return { context, store, fanout, localFanout, ownership, metrics, quotas, snapshots };
}
