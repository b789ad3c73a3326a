import type { LeaseKind, LeaseResult } from '@cam/protocol';
import type { Clock } from '../signalr/clock';

// Service leases: exactly one service instance handles a SAR operation or a convoy at a time. A lease
// is held under an ownerId for a TTL; its holder renews it (AcquireLease again) well within the TTL;
// a holder that dies stops renewing, the lease expires, and the next instance that asks takes it
// over. Both stores keep them (memory: this table; Redis: a key with a PX expiry, redis/scripts.ts).

export const DEFAULT_LEASE_TTL_MS = 5_000;

export function leaseName(kind: LeaseKind, id: string): string {
  return `${kind}:${id}`;
}

/** The leases of one hub process (the memory store). */
export class LeaseTable {
  private readonly leases = new Map<string, { holder: string; until: number }>();

  constructor(private readonly clock: Clock) {}

  acquire(kind: LeaseKind, id: string, holder: string, ttlMs: number): LeaseResult {
    const name = leaseName(kind, id);
    const now = this.clock.now();
    const current = this.leases.get(name);
    if (current && current.until > now && current.holder !== holder) return { held: false, holder: current.holder, ttlMs: current.until - now };
    this.leases.set(name, { holder, until: now + ttlMs });
    return { held: true, holder, ttlMs };
  }

  release(kind: LeaseKind, id: string, holder: string): boolean {
    const name = leaseName(kind, id);
    const current = this.leases.get(name);
    if (!current || current.holder !== holder) return false;
    this.leases.delete(name);
    return true;
  }
}
