// The ManualClock as the CAM hub relies on it: a big advance fires every interval tick on the way,
// each at its own time, and a timer armed by a callback fires within the same advance when due.
import { describe, expect, it } from 'vitest';
import { ManualClock } from '../../../src/signalr/clock';

describe('ManualClock (as the hand-over uses it)', () => {
  it('fires interval ticks and timeouts in time order, each seeing its due time', () => {
    const clock = new ManualClock(0);
    const seen: string[] = [];
    const retry = clock.setInterval(() => seen.push(`retry@${clock.now()}`), 1_000);
    clock.setTimeout(() => seen.push(`grace@${clock.now()}`), 2_500);
    clock.advance(3_200);
    expect(seen).toEqual(['retry@1000', 'retry@2000', 'grace@2500', 'retry@3000']);
    expect(clock.now()).toBe(3_200);
    retry.cancel();
    clock.advance(10_000);
    expect(seen).toHaveLength(4);
    expect(clock.pendingTimers).toBe(0);
  });

  it('a timer armed by a callback fires in the same advance when it falls due; a cancelled one never', () => {
    const clock = new ManualClock(0);
    const seen: number[] = [];
    const cancelled = clock.setTimeout(() => seen.push(-1), 500);
    clock.setTimeout(() => {
      cancelled.cancel();
      clock.setTimeout(() => seen.push(clock.now()), 100);
    }, 400);
    clock.advance(1_000);
    expect(seen).toEqual([500]);
    expect(() => clock.advance(-1)).toThrow(RangeError);
  });
});
