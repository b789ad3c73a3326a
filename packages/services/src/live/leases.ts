import type { LeaseKind } from '@cam/protocol';
import type { CamClient } from '@cam/client';
import type { LeaseGate } from '../services/bus';

// The services' leases over the hub (AcquireLease/ReleaseLease): a service asks for the lease of every
// operation or convoy it would handle, renews the ones it holds at a third of their TTL, and keeps
// asking for the others, so it takes one over when its holder stops renewing (it died). `holds` answers
// from the last reply, so the services stay synchronous.

export interface HubLeasesOptions {
  /** Lease TTL, ms (default 5000); renewed every third of it. */
  ttlMs?: number;
  log?: (message: string) => void;
}

export class HubLeases implements LeaseGate {
  readonly ttlMs: number;
  /** AcquireLease answers received (held or not). */
  answers = 0;
  private readonly wanted = new Map<string, { kind: LeaseKind; id: string }>();
  private readonly held = new Set<string>();
  private readonly gained: ((kind: LeaseKind, id: string) => void)[] = [];
  private readonly timer: ReturnType<typeof setInterval>;
  private readonly log: (message: string) => void;

  constructor(
    private readonly client: CamClient,
    options: HubLeasesOptions = {},
  ) {
    this.ttlMs = options.ttlMs ?? 5_000;
    this.log = options.log ?? (() => {});
    this.timer = setInterval(() => this.renew(), Math.max(100, Math.floor(this.ttlMs / 3)));
    this.timer.unref();
  }

  want(kind: LeaseKind, id: string): void {
    const name = `${kind}:${id}`;
    if (this.wanted.has(name)) return;
    this.wanted.set(name, { kind, id });
    void this.acquire(kind, id);
  }

  drop(kind: LeaseKind, id: string): void {
    const name = `${kind}:${id}`;
    this.wanted.delete(name);
    if (this.held.delete(name)) this.client.call('ReleaseLease', { kind, id }).catch((e: Error) => this.log(`releasing lease ${name}: ${e.message}`));
  }

  holds(kind: LeaseKind, id: string): boolean {
    return this.held.has(`${kind}:${id}`);
  }

  onGained(listener: (kind: LeaseKind, id: string) => void): void {
    this.gained.push(listener);
  }

  /** Stops renewing and gives every held lease up. */
  async close(): Promise<void> {
    clearInterval(this.timer);
    const releases = [...this.wanted.values()].filter(({ kind, id }) => this.holds(kind, id)).map(({ kind, id }) => this.client.call('ReleaseLease', { kind, id }).catch(() => {}));
    this.wanted.clear();
    this.held.clear();
    await Promise.all(releases);
  }

  private renew(): void {
    for (const { kind, id } of this.wanted.values()) void this.acquire(kind, id);
  }

  private async acquire(kind: LeaseKind, id: string): Promise<void> {
    const name = `${kind}:${id}`;
    try {
      const result = await this.client.call('AcquireLease', { kind, id, ttlMs: this.ttlMs });
      this.answers++;
      if (!this.wanted.has(name)) return;
      const had = this.held.has(name);
      if (result.held) this.held.add(name);
      else this.held.delete(name);
      if (had && !result.held) this.log(`lease ${name} lost to ${result.holder}`);
      if (!had && result.held) for (const listener of this.gained) listener(kind, id);
    } catch (error) {
      // Unknown to the hub, or the hub away: a lease not renewed in time is not held.
      this.log(`lease ${name}: ${(error as Error).message}`);
    }
  }
}
