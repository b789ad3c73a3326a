import { hostname } from 'node:os';
import { randomBytes } from 'node:crypto';
import { Counter, Gauge, type Registry } from 'prom-client';
import type { WorldDescription } from '@cam/protocol';
import type { Clock } from '../../signalr/clock';
import type { LocalFanout } from '../local-fanout';
import type { OwnershipService } from '../ownership';
import { RedisFanout } from '../redis-fanout';
import { RedisWorldStore } from '../redis-store';
import { keysFor } from './keys';
import { RedisLink, type LinkHealth } from './link';

// One hub process's part of a world kept in Redis (CAM_REDIS_URL): the link, the store, the fan-out,
// their metrics and the resynchronisation when Redis comes back.

export interface CamRedisOptions {
  /** `redis://[user:password@]host:port[/db]`. */
  url: string;
  /** Key and channel prefix (default `cam:`). */
  prefix?: string;
  /** This process's id (default host-pid-random: unique per start). */
  processId?: string;
  /** RedisStoreOptions.stateWriteMs (default 250). */
  stateWriteMs?: number;
  /** RedisFanoutOptions.stateTickMs (default 5). */
  stateTickMs?: number;
  /** RedisStoreOptions.processTtlMs (default 5000). */
  processTtlMs?: number;
  log?: (message: string) => void;
}

export function newProcessId(): string {
  return `${hostname()}-${process.pid}-${randomBytes(3).toString('hex')}`;
}

export class RedisWorld {
  readonly processId: string;
  readonly link: RedisLink;
  readonly store: RedisWorldStore;
  fanout: RedisFanout | undefined;
  /** Sessions of dead hub processes this process took over (their connections' agents moved on). */
  reaped = 0;
  private readonly options: CamRedisOptions;
  private reaper: ReturnType<typeof setInterval> | undefined;

  private constructor(world: WorldDescription, options: CamRedisOptions, clock: Clock | undefined) {
    this.options = options;
    this.processId = options.processId ?? newProcessId();
    this.link = new RedisLink({ url: options.url, ...(options.log ? { log: options.log } : {}) });
    this.store = new RedisWorldStore(world, this.link.commands, {
      processId: this.processId,
      ...(options.prefix !== undefined ? { prefix: options.prefix } : {}),
      ...(options.stateWriteMs !== undefined ? { stateWriteMs: options.stateWriteMs } : {}),
      ...(options.processTtlMs !== undefined ? { processTtlMs: options.processTtlMs } : {}),
      ...(clock ? { clock } : {}),
    });
  }

  /** Connects to Redis (the hub does not start without it) and marks this process alive. */
  static async connect(world: WorldDescription, options: CamRedisOptions, clock?: Clock): Promise<RedisWorld> {
    const redis = new RedisWorld(world, options, clock);
    try {
      await redis.link.connect();
      await redis.store.beat();
    } catch (error) {
      await redis.link.close();
      throw new Error(`CAM_REDIS_URL: cannot reach Redis at ${options.url}: ${(error as Error).message}`);
    }
    return redis;
  }

  /** The fan-out over this world's channels, delivering locally through `local`. */
  makeFanout(local: LocalFanout): RedisFanout {
    const store = this.store;
    this.fanout = new RedisFanout(local, {
      processId: this.processId,
      keys: keysFor(this.options.prefix),
      publisher: this.link.commands,
      processOf: (connectionId) => store.processOf(connectionId),
      isLocal: (connectionId) => store.isLocalSession(connectionId),
      contents: () => store.contents(),
      ...(this.options.stateTickMs !== undefined ? { stateTickMs: this.options.stateTickMs } : {}),
      ...(this.options.log ? { log: this.options.log } : {}),
    });
    return this.fanout;
  }

  /**
   * Subscribes the fan-out's channels and the owners channel (then the store checks states against its
   * owner cache); after every outage, resubscribed by the client, it resynchronises.
   */
  async listen(): Promise<void> {
    const fanout = this.fanout;
    if (!fanout) throw new Error('RedisWorld.listen before makeFanout');
    for (const [channel, handler] of Object.entries(fanout.channels())) await this.link.subscriber.subscribe(channel, handler, true);
    const owners = this.store.owners;
    await this.link.subscriber.subscribe(this.store.keys.ownersChannel, (message) => owners.receive(message));
    // A lost connection may have lost changes: the cache is emptied at once, and used again once a probe comes back.
    this.link.onLost(() => owners.reset());
    this.store.startOwnerCache();
    this.link.onRestored(() => {
      void this.store.beat().catch(() => {});
      fanout.resync().catch((error: Error) => this.options.log?.(`resync failed: ${error.message}`));
    });
  }

  /**
   * Every processTtlMs, looks for sessions of hub processes that stopped without a goodbye (SIGKILL,
   * a crash: no heartbeat). Deleting such a session is the claim (HDEL answers 1 to one process
   * only); the claimant runs the ordinary disconnect path for it (an abrupt loss: the hand-over's
   * grace period, then workers, or the owner reclaims on any process).
   */
  startReaper(ownership: OwnershipService): void {
    const store = this.store;
    const sweep = async () => {
      const sessions = await store.allSessions();
      const alive = await store.liveProcesses(sessions.map((s) => s.process));
      for (const session of sessions) {
        if (alive.has(session.process)) continue;
        const claimed = (await this.link.commands.sendCommand(['HDEL', store.keys.sessions, session.connectionId])) === 1;
        if (!claimed) continue;
        this.reaped++;
        await ownership.connectionClosed(session, false, `its hub process ${session.process} stopped`);
      }
    };
    let running = false;
    this.reaper = setInterval(() => {
      if (running || !this.link.health().ok) return;
      running = true;
      sweep()
        .catch((error: Error) => this.options.log?.(`sweeping sessions of stopped processes failed: ${error.message}`))
        .finally(() => (running = false));
    }, store.processTtlMs);
    this.reaper.unref();
  }

  health(): LinkHealth {
    return this.link.health();
  }

  /** The Redis series of /metrics. */
  registerMetrics(registry: Registry): void {
    const self = this;
    const registers = [registry];
    new Gauge({
      name: 'cam_redis_up',
      help: 'Whether both Redis connections of this hub process are ready (1) or not (0)',
      registers,
      collect() {
        this.set(self.link.health().ok ? 1 : 0);
      },
    });
    counter(registry, 'cam_redis_outages_total', 'Times Redis became unreachable for this hub process', () => self.link.outages);
    counter(registry, 'cam_redis_state_writes_total', 'Coalesced agent states written to Redis', () => self.store.statesWritten);
    counter(registry, 'cam_redis_state_write_failures_total', 'Coalesced state writes that failed (kept for the next write)', () => self.store.stateWriteFailures);
    counter(registry, 'cam_redis_owner_cache_resets_total', 'Times the owner cache was emptied (a lost connection, a gap in the owner changes, no probe back in time)', () => self.store.owners.resets);
    counter(registry, 'cam_redis_states_dropped_total', 'States dropped because Redis was unreachable when they arrived (neither stored nor fanned out)', () => self.store.statesDroppedUnreachable);
    counter(registry, 'cam_redis_owner_reads_total', 'State batches whose owner fields were read from Redis (the owner cache could not answer)', () => self.store.ownerReads);
    const channels = ['events', 'states', 'direct'] as const;
    const fan = () => self.fanout?.counts;
    for (const direction of ['published', 'received'] as const) {
      labelled(registry, `cam_backplane_${direction}_total`, `Backplane messages ${direction} by this hub process, by channel`, () =>
        channels.map((c) => [c, fan()?.[direction][c] ?? 0]),
      );
    }
    labelled(registry, 'cam_backplane_missed_total', 'Backplane messages of other processes this one never got (pub/sub drops them while Redis is away), by channel', () =>
      channels.map((c) => [c, fan()?.missed[c] ?? 0]),
    );
    counter(registry, 'cam_backplane_undeliverable_total', 'Sends to a connection that no live hub process holds', () => fan()?.undeliverable ?? 0);
    counter(registry, 'cam_backplane_publish_failures_total', 'Publishes that failed (Redis away)', () => fan()?.publishFailures ?? 0);
    counter(registry, 'cam_redis_reaped_sessions_total', 'Sessions of stopped hub processes this process took over (their agents went through the hand-over)', () => self.reaped);
    counter(registry, 'cam_backplane_resyncs_total', 'Times subscribers were brought up to date from the store after Redis came back', () => fan()?.resyncs ?? 0);
  }

  async close(): Promise<void> {
    if (this.reaper) clearInterval(this.reaper);
    this.fanout?.dispose();
    await this.store.close();
    // Sessions of this process are gone with it.
    await this.link.commands.sendCommand(['DEL', this.store.keys.process(this.processId)]).catch(() => {});
    await this.link.close();
  }
}

/** A counter that follows a number kept elsewhere (read when scraped). */
function counter(registry: Registry, name: string, help: string, read: () => number): void {
  let reported = 0;
  new Counter({
    name,
    help,
    registers: [registry],
    collect() {
      const value = read();
      if (value > reported) this.inc(value - reported);
      reported = Math.max(reported, value);
    },
  });
}

function labelled(registry: Registry, name: string, help: string, read: () => [string, number][]): void {
  const reported = new Map<string, number>();
  new Counter({
    name,
    help,
    labelNames: ['channel'],
    registers: [registry],
    collect() {
      for (const [channel, value] of read()) {
        const before = reported.get(channel) ?? 0;
        this.inc({ channel }, value - before);
        reported.set(channel, Math.max(before, value));
      }
    },
  });
}
