import { describe, expect, it } from 'vitest';
import type { AgentRecord } from '../src/store';
import { Trails } from '../src/scene/trails';

// Trails follow the agents they are given (the live ones): an agent no longer passed in loses its trail.

const rec = (id: string) => ({ id, owned: false, ownerKind: 'tab' }) as AgentRecord;

describe('Trails', () => {
  it('keeps a trail only for the agents passed in, and draws segments only between sampled points', () => {
    const trails = new Trails();
    const a = rec('a');
    const b = rec('b');
    let now = 0;
    for (let k = 0; k < 4; k++) trails.update((now += 300), (fn) => [a, b].forEach((r, i) => fn(r, k, i, 100)), 2);
    expect(trails.count).toBe(2);
    // 4 samples each: 3 segments of 2 vertices per agent.
    expect(trails.lines.geometry.drawRange.count).toBe(2 * 3 * 2);
    trails.update((now += 300), (fn) => fn(a, 4, 0, 100), 1); // b went stale
    expect(trails.count).toBe(1);
    expect(trails.lines.geometry.drawRange.count).toBe(4 * 2);
    trails.update(now + 10, (fn) => fn(a, 5, 0, 100), 1); // sooner than the 4 Hz sampling: nothing rewritten
    expect(trails.lines.geometry.drawRange.count).toBe(4 * 2);
  });
});
