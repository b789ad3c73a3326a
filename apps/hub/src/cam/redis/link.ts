import { createClient } from 'redis';
import type { RedisCommands } from './runner';
import { CamError } from '../errors';

// The hub process's two connections to Redis: one for commands and publishing, one for pub/sub
// (a subscribed connection takes no other commands). Both reconnect on their own; while either is
// away the link is down with a reason (/healthz answers 503 with it), commands fail at once with
// "registry unavailable: ..." (no offline queue: a hub method must not hang), and when both are back
// the `onRestored` listeners run (the fan-out resynchronises its subscribers).

export interface RedisLinkOptions {
  url: string;
  /** Longest pause between two reconnect attempts, ms (default 1000). */
  maxRetryMs?: number;
  log?: (message: string) => void;
}

type Client = ReturnType<typeof createClient>;

export type LinkHealth = { ok: true } | { ok: false; reason: string };

export class RedisLink {
  readonly url: string;
  readonly commandClient: Client;
  readonly subscriber: Client;
  /** Commands that turn the client's offline errors into a message for hub callers. */
  readonly commands: RedisCommands;
  /** Times the link went down since the process started. */
  outages = 0;
  private down = new Map<string, string>();
  private everReady = false;
  private readonly restored: (() => void)[] = [];
  private readonly lost: (() => void)[] = [];
  private readonly log: (message: string) => void;
  private closing = false;

  constructor(options: RedisLinkOptions) {
    this.url = options.url;
    this.log = options.log ?? (() => {});
    const maxRetry = options.maxRetryMs ?? 1_000;
    // At start a few quick tries, then give up (the hub refuses to start); once connected, retry forever.
    const reconnectStrategy = (retries: number, cause: Error) =>
      !this.everReady && retries >= 3 ? cause : Math.min(50 * 2 ** Math.min(retries, 10), maxRetry);
    const socket = { reconnectStrategy, connectTimeout: 2_000 };
    this.commandClient = createClient({ url: options.url, socket, disableOfflineQueue: true });
    this.subscriber = createClient({ url: options.url, socket });
    this.watch(this.commandClient, 'commands');
    this.watch(this.subscriber, 'pub/sub');
    const client = this.commandClient;
    this.commands = {
      sendCommand: async (args) => {
        try {
          return await client.sendCommand(args);
        } catch (error) {
          // A refusal with its reason: counted, and a state publisher is told (StatesRefused).
          if (!this.healthy()) throw new CamError('unavailable', `registry unavailable: Redis at ${redacted(this.url)} is unreachable (${this.reason()}); try again shortly`);
          throw error;
        }
      },
    };
  }

  /** Connects both clients (fails when Redis is not reachable at start: the hub does not start without it). */
  async connect(): Promise<void> {
    await Promise.all([this.commandClient.connect(), this.subscriber.connect()]);
    this.everReady = true;
  }

  health(): LinkHealth {
    return this.healthy() ? { ok: true } : { ok: false, reason: `Redis at ${redacted(this.url)} unreachable: ${this.reason()}` };
  }

  /** Runs whenever either connection reports an error (it may have lost messages). */
  onLost(listener: () => void): void {
    this.lost.push(listener);
  }

  /** Runs after every return of Redis (both connections ready again after an outage). */
  onRestored(listener: () => void): void {
    this.restored.push(listener);
  }

  async close(): Promise<void> {
    this.closing = true;
    await Promise.allSettled([this.commandClient.close(), this.subscriber.close()]);
  }

  private healthy(): boolean {
    return this.down.size === 0 && this.commandClient.isReady && this.subscriber.isReady;
  }

  private reason(): string {
    return [...this.down].map(([which, why]) => `${which}: ${why}`).join('; ') || 'connecting';
  }

  private watch(client: Client, which: string): void {
    // An 'error' listener is required: without one an unreachable Redis would end the process.
    client.on('error', (error: Error) => {
      if (this.closing) return;
      for (const listener of this.lost) listener();
      const first = this.down.size === 0;
      this.down.set(which, error.message || error.name);
      if (first && this.everReady) {
        this.outages++;
        this.log(`Redis ${which} connection lost: ${error.message}`);
      }
    });
    client.on('ready', () => {
      const wasDown = this.down.size > 0;
      this.down.delete(which);
      if (wasDown && this.down.size === 0 && this.everReady && this.healthy()) {
        this.log('Redis reachable again; resynchronising');
        for (const listener of this.restored) listener();
      }
    });
  }
}

/** The URL without a password, for logs and /healthz. */
export function redacted(url: string): string {
  try {
    const u = new URL(url);
    if (u.password) u.password = '***';
    return u.toString();
  } catch {
    return 'the configured URL';
  }
}
