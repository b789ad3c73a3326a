import type { ConflictAdvisory, ConflictPairInfo } from '@cam/protocol';

// The conflict service's latest advisory as this tab holds it. Advisories are transient (the hub keeps
// none): each replaces the previous one, and one older than STALE_MS is dropped, so a service that
// stopped does not leave lines behind.

export const STALE_MS = 5_000;

/** Time to conflict thresholds (seconds) and their colours: now / soon / later / beyond. */
export const CONFLICT_BANDS: readonly { below: number; color: number; label: string }[] = [
  { below: 0.001, color: 0xff2d55, label: 'now' },
  { below: 10, color: 0xff7a1a, label: '< 10 s' },
  { below: 20, color: 0xffd21a, label: '< 20 s' },
  { below: Infinity, color: 0x7fd35b, label: '≥ 20 s' },
];

/** When the pair enters the protected zone, s from the advisory (0 when in it now or unbounded). */
export function timeToConflict(c: ConflictPairInfo): number {
  if (c.loss) return 0;
  return Math.max(0, c.tin ?? 0);
}

export function conflictColor(c: ConflictPairInfo): number {
  const t = timeToConflict(c);
  return CONFLICT_BANDS.find((b) => t < b.below)!.color;
}

export class Advisories {
  private latest: ConflictAdvisory | undefined;
  private receivedAt = 0;
  /** Grows with every advisory received (panels redraw on change). */
  version = 0;

  set(advisory: ConflictAdvisory, nowMs: number): void {
    this.latest = advisory;
    this.receivedAt = nowMs;
    this.version++;
  }

  /** The advisory in force, if one arrived within STALE_MS. */
  current(nowMs: number): ConflictAdvisory | undefined {
    if (!this.latest || nowMs - this.receivedAt > STALE_MS) return undefined;
    return this.latest;
  }
}
