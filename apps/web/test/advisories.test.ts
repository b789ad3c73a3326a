import { describe, expect, it } from 'vitest';
import type { ConflictAdvisory, ConflictPairInfo } from '@cam/protocol';
import { Advisories, CONFLICT_BANDS, STALE_MS, conflictColor, timeToConflict } from '../src/conflicts/advisories';

const pair = (over: Partial<ConflictPairInfo>): ConflictPairInfo => ({ a: 'a', b: 'b', tcpa: 20, dcpa: 5, tin: 15, tout: 25, loss: false, ...over });
const advisory = (conflicts: ConflictPairInfo[]): ConflictAdvisory => ({ issuedBy: 's', t: 1, rpz: 30, hpz: 10, lookahead: 30, conflicts, resolutions: [], resuming: [] });

describe('conflict advisories in the tab', () => {
  it('colour a pair by its time to conflict: now (a loss, or inside the zone), under 10 s, under 20 s, later', () => {
    expect(conflictColor(pair({ loss: true, tin: -3 }))).toBe(CONFLICT_BANDS[0].color);
    expect(conflictColor(pair({ tin: -1 }))).toBe(CONFLICT_BANDS[0].color); // entered already
    expect(conflictColor(pair({ tin: undefined, tout: undefined }))).toBe(CONFLICT_BANDS[0].color); // unbounded: in it
    expect(conflictColor(pair({ tin: 9.9 }))).toBe(CONFLICT_BANDS[1].color);
    expect(conflictColor(pair({ tin: 10 }))).toBe(CONFLICT_BANDS[2].color);
    expect(conflictColor(pair({ tin: 25 }))).toBe(CONFLICT_BANDS[3].color);
    expect(timeToConflict(pair({ tin: 12.5 }))).toBe(12.5);
    expect(timeToConflict(pair({ loss: true, tin: 4 }))).toBe(0);
  });

  it('keep the latest advisory and drop it once stale', () => {
    const held = new Advisories();
    expect(held.current(0)).toBeUndefined();
    const first = advisory([pair({})]);
    held.set(first, 1_000);
    const second = advisory([]);
    held.set(second, 2_000);
    expect(held.current(2_000 + STALE_MS)).toBe(second);
    expect(held.current(2_001 + STALE_MS)).toBeUndefined();
    expect(held.version).toBe(2);
  });
});
