import { describe, expect, it } from 'vitest';
import { ManualClock } from '../../src/signalr/clock';

describe('ManualClock', () => {
  it('fires timeouts in due order, each at its own time, and never before', () => {
    const clock = new ManualClock(0);
    const fired: Array<[string, number]> = [];
    clock.setTimeout(() => fired.push(['b', clock.now()]), 20);
    clock.setTimeout(() => fired.push(['a', clock.now()]), 10);
    clock.setTimeout(() => fired.push(['c', clock.now()]), 20);
    clock.advance(9);
    expect(fired).toEqual([]);
    clock.advance(11);
    expect(fired).toEqual([['a', 10], ['b', 20], ['c', 20]]);
    expect(clock.now()).toBe(20);
    expect(clock.pendingTimers).toBe(0);
  });

  it('repeats intervals until cancelled, and a cancelled timeout never fires', () => {
    const clock = new ManualClock(0);
    const ticks: number[] = [];
    const interval = clock.setInterval(() => ticks.push(clock.now()), 5);
    const dropped = clock.setTimeout(() => ticks.push(-1), 7);
    dropped.cancel();
    clock.advance(16);
    expect(ticks).toEqual([5, 10, 15]);
    interval.cancel();
    clock.advance(100);
    expect(ticks).toEqual([5, 10, 15]);
  });

  it('runs timers armed by a firing timer within the same advance', () => {
    const clock = new ManualClock(0);
    const seen: number[] = [];
    clock.setTimeout(() => clock.setTimeout(() => seen.push(clock.now()), 3), 2);
    clock.advance(5);
    expect(seen).toEqual([5]);
  });

  it('refuses to go back in time', () => {
    expect(() => new ManualClock().advance(-1)).toThrow(/ms must be >= 0/);
  });
});
