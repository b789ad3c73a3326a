// This process's copy of the owner fields (ownerId, connection, epoch) of the agents it checks states
// for, so PublishStates needs no Redis round trip before its fan-out. It is kept correct by Redis
// itself: every script that changes an owner (claim, transfer, removal) numbers the change (INCR
// `<p>owner-seq`) and publishes it on `<p>owners` in the same atomic call, so every process hears
// every change, in order. The rules:
//
// - Newer knowledge wins: every entry remembers the change number it is known true at; a change
//   applies only when its number is higher, and a bulk read (OWNERS_OF, which returns the number it
//   read at) fills the cache only when it is at least as new as everything heard so far.
// - Trusted only while the channel is proven to deliver: every `probeMs` the process publishes a
//   probe through the same channel. Pub/sub keeps order, so when a probe sent at time T comes back,
//   every change made before T has arrived. The cache is used only while the newest probe back was
//   sent less than `maxAgeMs` ago; otherwise it is emptied and states are checked by the script. So a
//   state of a former owner is accepted at most `maxAgeMs` after the change (normally only until the
//   change's own message arrives, one pub/sub delivery).
// - A gap in the change numbers (a message lost: the subscriber reconnected) or a lost connection
//   empties the cache at once.

/** The owner fields the state rules read. */
export interface OwnerFields {
  readonly ownerId: string;
  readonly connectionId: string;
  readonly epoch: number;
}

interface Entry extends OwnerFields {
  /** The change number this entry is known true at. */
  readonly at: number;
}

/** A message on `<p>owners`, as the scripts publish it (JSON). */
type OwnerMessage =
  /** An owner set by a claim or a transfer. */
  | { s: number; i: string; o: string; n: string; e: number }
  /** A removal. */
  | { s: number; i: string; r: 1 }
  /** A probe (no change): the current change number and the probing process's token. */
  | { s: number; probe: string };

export interface OwnerCacheOptions {
  /** Sends a probe carrying `token` on the owners channel (a script that reads the change number atomically). */
  probe(token: string): Promise<unknown>;
  /** Milliseconds, monotonic. */
  now(): number;
  /** How often to probe, ms (default 100). */
  probeMs?: number;
  /** Longest time a change may go unseen while the cache is used, ms (default 500). */
  maxAgeMs?: number;
}

export const DEFAULT_OWNER_PROBE_MS = 100;
export const DEFAULT_OWNER_CACHE_MAX_AGE_MS = 500;

export class OwnerCache {
  readonly probeMs: number;
  readonly maxAgeMs: number;
  private readonly entries = new Map<string, Entry>();
  /** Highest change number known (heard on the channel or returned by this process's own scripts). */
  private known = -1;
  /** Highest change number heard on the channel (for the gap check); -1 before the first message. */
  private heard = -1;
  /** When the newest probe that came back was sent; -Infinity: none since the last reset. */
  private provenAt = Number.NEGATIVE_INFINITY;
  private readonly sent = new Map<string, number>();
  private probes = 0;
  private readonly token: string;
  private timer: ReturnType<typeof setInterval> | undefined;
  /** Counts for the metrics: resets (gaps, lost connections, stale probes), lookups served. */
  resets = 0;
  hits = 0;
  misses = 0;

  constructor(
    processId: string,
    private readonly options: OwnerCacheOptions,
  ) {
    this.token = `${processId}:`;
    this.probeMs = options.probeMs ?? DEFAULT_OWNER_PROBE_MS;
    this.maxAgeMs = options.maxAgeMs ?? DEFAULT_OWNER_CACHE_MAX_AGE_MS;
    if (!(this.probeMs > 0) || !(this.maxAgeMs > this.probeMs)) throw new RangeError(`owner cache: need 0 < probeMs < maxAgeMs, got ${this.probeMs} and ${this.maxAgeMs}`);
  }

  /** Starts probing (call once the owners channel is subscribed). */
  start(): void {
    if (this.timer) return;
    const probe = () => {
      const token = `${this.token}${++this.probes}`;
      this.sent.set(token, this.options.now());
      // Probes that never come back are forgotten after a while (Redis away).
      if (this.sent.size > 64) this.sent.delete(this.sent.keys().next().value!);
      this.options.probe(token).catch(() => {});
    };
    probe();
    this.timer = setInterval(probe, this.probeMs);
    this.timer.unref();
  }

  stop(): void {
    if (this.timer) clearInterval(this.timer);
    this.timer = undefined;
    this.reset();
  }

  /** Whether the cache may be used now. */
  usable(): boolean {
    if (this.options.now() - this.provenAt <= this.maxAgeMs) return true;
    // Not proven lately: what it holds may be missing a change.
    this.clear();
    return false;
  }

  /** The owner fields of every id, or undefined when one is missing or the cache may not be used. */
  lookup(ids: readonly string[]): Entry[] | undefined {
    if (!this.usable()) return undefined;
    const out: Entry[] = new Array(ids.length);
    for (let i = 0; i < ids.length; i++) {
      const entry = this.entries.get(ids[i]);
      if (!entry) {
        this.misses++;
        return undefined;
      }
      out[i] = entry;
    }
    this.hits++;
    return out;
  }

  /**
   * Fills the cache from a bulk read made at change number `at` (entries undefined: no such agent).
   * Ignored when something newer was heard meanwhile: the read may be older than that change.
   */
  fill(at: number, ids: readonly string[], fields: readonly (OwnerFields | undefined)[]): void {
    if (!this.usable() || at < this.known) return;
    this.known = at;
    for (let i = 0; i < ids.length; i++) {
      const f = fields[i];
      if (f) this.set(ids[i], f, at);
    }
  }

  /** A change made by this process's own script (its reply carries the change number). */
  changed(id: string, fields: OwnerFields | undefined, at: number): void {
    if (at > this.known) this.known = at;
    if (fields) this.set(id, fields, at);
    else this.remove(id, at);
  }

  /** Forgets everything (a lost connection); the cache is used again once a new probe comes back. */
  reset(): void {
    this.clear();
    this.provenAt = Number.NEGATIVE_INFINITY;
    this.heard = -1;
    this.known = -1;
  }

  /** A message of the owners channel. */
  receive(raw: string): void {
    let m: OwnerMessage;
    try {
      m = JSON.parse(raw) as OwnerMessage;
    } catch {
      return;
    }
    if (typeof m.s !== 'number') return;
    // The numbers must follow on from the last one heard (a probe repeats it): otherwise a change was
    // lost (or Redis lost its data), and nothing held can be vouched for. The first message after a
    // reset cannot be checked either.
    const expected = 'probe' in m ? this.heard : this.heard + 1;
    if (this.heard < 0 || m.s !== expected) {
      this.clear();
      // Numbers that went back (Redis lost its data) start the count again.
      if (m.s < this.heard) this.known = m.s;
    }
    this.heard = m.s;
    if (m.s > this.known) this.known = m.s;
    if ('probe' in m) {
      const sentAt = this.sent.get(m.probe);
      if (sentAt !== undefined) {
        this.sent.delete(m.probe);
        if (sentAt > this.provenAt) this.provenAt = sentAt;
      }
    } else if ('r' in m) this.remove(m.i, m.s);
    else this.set(m.i, { ownerId: m.o, connectionId: m.n, epoch: Number(m.e) }, m.s);
  }

  get size(): number {
    return this.entries.size;
  }

  private clear(): void {
    if (this.entries.size === 0) return;
    this.entries.clear();
    this.resets++;
  }

  private set(id: string, f: OwnerFields, at: number): void {
    const before = this.entries.get(id);
    if (before && before.at > at) return;
    this.entries.set(id, { ownerId: f.ownerId, connectionId: f.connectionId, epoch: f.epoch, at });
  }

  private remove(id: string, at: number): void {
    const before = this.entries.get(id);
    if (before && before.at <= at) this.entries.delete(id);
  }
}
