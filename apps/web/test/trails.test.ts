import { describe, expect, it } from 'vitest';
import type { AgentRecord } from '../src/store';
import { MAX_DRAWN_TRAILS, Trails } from '../src/scene/trails';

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

  it('draws only the nearest MAX_DRAWN_TRAILS to the eye, plus the ones it must always draw, and keeps every ring sampled', () => {
    const trails = new Trails();
    const n = MAX_DRAWN_TRAILS * 3;
    // Agent i stands i metres east of the eye; the farthest one is always drawn (selected).
    const agents = Array.from({ length: n }, (_, i) => rec(`a${i}`));
    const always = new Set([`a${n - 1}`]);
    const eye = { x: 0, y: 0, z: 0 };
    let now = 0;
    const feed = (k: number, e = eye) => trails.update((now += 300), (fn) => agents.forEach((r, i) => fn(r, i + 1, k, 0)), n, { eye: e, always });
    for (let k = 0; k < 3; k++) feed(k);
    expect(trails.count).toBe(n); // every live agent's ring
    expect(trails.drawn).toBe(MAX_DRAWN_TRAILS + 1);
    // 3 samples: 2 segments of 2 vertices per drawn trail.
    expect(trails.lines.geometry.drawRange.count).toBe((MAX_DRAWN_TRAILS + 1) * 2 * 2);
    const pos = trails.lines.geometry.getAttribute('position').array as Float32Array;
    const xs = new Set<number>();
    for (let v = 0; v < trails.lines.geometry.drawRange.count; v++) xs.add(pos[v * 3]);
    expect(xs.has(1)).toBe(true); // the nearest
    expect(xs.has(MAX_DRAWN_TRAILS)).toBe(true); // the last of the nearest
    expect(xs.has(MAX_DRAWN_TRAILS + 1)).toBe(false); // the first beyond
    expect(xs.has(n)).toBe(true); // always drawn
    // The eye moves to the far end: those agents' trails are drawn with the history already sampled.
    feed(3, { x: n, y: 0, z: 0 });
    expect(trails.drawn).toBe(MAX_DRAWN_TRAILS + 1);
    expect(trails.lines.geometry.drawRange.count).toBe((MAX_DRAWN_TRAILS + 1) * 3 * 2);
  });

  it('draws every trail when no focus is given or when there are few agents', () => {
    const all = new Trails();
    const many = Array.from({ length: MAX_DRAWN_TRAILS * 2 }, (_, i) => rec(`m${i}`));
    // 13 samples: full rings of 12 segments, more than the buffer first made holds.
    for (let k = 0; k < 13; k++) all.update(300 * (k + 1), (fn) => many.forEach((r, i) => fn(r, i, k, 0)), many.length);
    expect(all.drawn).toBe(many.length);
    expect(all.lines.geometry.drawRange.count).toBe(many.length * 12 * 2);
    const pos = all.lines.geometry.getAttribute('position').array as Float32Array;
    expect(pos[(many.length * 12 * 2 - 1) * 3]).toBe(many.length - 1); // the last trail's last vertex was written
    const trails = new Trails();
    const agents = Array.from({ length: 10 }, (_, i) => rec(`b${i}`));
    let now = 0;
    for (let k = 0; k < 2; k++) trails.update((now += 300), (fn) => agents.forEach((r, i) => fn(r, i * 1e4, k, 0)), 10, { eye: { x: 0, y: 0, z: 0 } });
    expect(trails.drawn).toBe(10);
    expect(trails.lines.geometry.drawRange.count).toBe(10 * 2);
  });
});
