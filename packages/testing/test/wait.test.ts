import { describe, expect, it } from 'vitest';
import { rng, until, within } from '../src/index';

describe('within', () => {
  it('passes the value through when the promise settles in time', async () => {
    await expect(within(Promise.resolve(7), 1_000, 'seven')).resolves.toBe(7);
  });

  it('rejects after the bound, naming what was awaited', async () => {
    await expect(within(new Promise<never>(() => {}), 20, 'the AdoptAgents call')).rejects.toThrow(
      'timed out after 20 ms waiting for the AdoptAgents call',
    );
  });

  it('passes a rejection through unchanged', async () => {
    await expect(within(Promise.reject(new Error('refused')), 1_000, 'x')).rejects.toThrow('refused');
  });
});

describe('until', () => {
  it('resolves with the first value that is neither undefined nor false, sync or async', async () => {
    let calls = 0;
    await expect(until(() => (++calls >= 3 ? `after ${calls}` : undefined), 1_000, 'three calls', { everyMs: 1 })).resolves.toBe('after 3');
    let n = 0;
    await expect(until(async () => ++n === 2, 1_000, 'two', { everyMs: 1 })).resolves.toBe(true);
  });

  it('takes 0 and the empty string as values, not as "not yet"', async () => {
    await expect(until(() => 0, 1_000, 'zero')).resolves.toBe(0);
    await expect(until(() => '', 1_000, 'empty')).resolves.toBe('');
  });

  it('rejects after the bound, naming the condition', async () => {
    await expect(until(() => false, 30, 'the worker holds 5 agents', { everyMs: 5 })).rejects.toThrow(
      'timed out after 30 ms waiting until the worker holds 5 agents',
    );
  });
});

describe('rng', () => {
  it('gives the same numbers for the same seed, other numbers for another, all in [0, 1)', () => {
    const a = rng(42);
    const b = rng(42);
    const c = rng(43);
    const xs = Array.from({ length: 100 }, () => a());
    expect(Array.from({ length: 100 }, () => b())).toEqual(xs);
    expect(Array.from({ length: 100 }, () => c())).not.toEqual(xs);
    expect(xs.every((x) => x >= 0 && x < 1)).toBe(true);
  });
});
