// The owner cache alone (its probes and clock in the test's hands): changes apply in number order, a
// bulk read older than what was heard never overwrites it, a gap or an unanswered probe empties it,
// and it is only used while a probe sent within its bound came back.
import { describe, expect, it } from 'vitest';
import { OwnerCache } from '../../../src/cam/redis-owner-cache';

function harness(maxAgeMs = 500) {
  let now = 0;
  const probes: string[] = [];
  const cache = new OwnerCache('p1', { probe: async (token) => probes.push(token), now: () => now, probeMs: 100, maxAgeMs });
  let seq = 0;
  return {
    cache,
    probes,
    advance: (ms: number) => (now += ms),
    /** The probe sent last comes back, carrying the change number `s` (the current one by default). */
    answer: (s = seq) => cache.receive(JSON.stringify({ s, probe: probes[probes.length - 1] })),
    claim: (id: string, o: string, n: string, e: number) => cache.receive(JSON.stringify({ s: ++seq, i: id, o, n, e })),
    remove: (id: string) => cache.receive(JSON.stringify({ s: ++seq, i: id, r: 1 })),
    skip: () => ++seq,
    get seq() {
      return seq;
    },
  };
}

const fields = (ownerId: string, connectionId: string, epoch: number) => ({ ownerId, connectionId, epoch });

describe('owner cache', () => {
  it('is not used before a probe came back, then answers from the changes it heard', () => {
    const h = harness();
    h.cache.start();
    h.claim('x', 'tab-a', 'ca', 1);
    expect(h.cache.lookup(['x'])).toBeUndefined();
    h.answer();
    // The first message after a reset cannot be vouched for: the probe emptied the cache.
    expect(h.cache.lookup(['x'])).toBeUndefined();
    h.claim('x', 'tab-a', 'ca', 1);
    expect(h.cache.lookup(['x'])).toMatchObject([fields('tab-a', 'ca', 1)]);
    h.claim('x', 'w-1', 'cw', 2);
    expect(h.cache.lookup(['x'])).toMatchObject([fields('w-1', 'cw', 2)]);
    h.remove('x');
    expect(h.cache.lookup(['x'])).toBeUndefined();
    h.cache.stop();
  });

  it('stops answering (and empties) once the newest probe back is older than its bound', () => {
    const h = harness(500);
    h.cache.start();
    h.answer();
    h.claim('x', 'tab-a', 'ca', 1);
    h.advance(400);
    expect(h.cache.lookup(['x'])).toHaveLength(1);
    h.advance(101);
    expect(h.cache.lookup(['x'])).toBeUndefined();
    expect(h.cache.size).toBe(0);
    // A probe sent now and answered makes it usable again, but what it held is gone.
    h.cache.stop();
    h.cache.start();
    h.answer();
    expect(h.cache.lookup(['x'])).toBeUndefined();
    h.cache.stop();
  });

  it('a gap in the change numbers empties it', () => {
    const h = harness();
    h.cache.start();
    h.answer();
    h.claim('x', 'tab-a', 'ca', 1);
    h.claim('y', 'tab-a', 'ca', 1);
    h.skip(); // a change of x nobody heard (the subscriber was away)
    h.claim('z', 'tab-b', 'cb', 1);
    expect(h.cache.lookup(['x'])).toBeUndefined();
    expect(h.cache.lookup(['z'])).toMatchObject([fields('tab-b', 'cb', 1)]);
    // A probe that carries a number beyond the last heard empties it too.
    h.skip();
    h.answer();
    expect(h.cache.lookup(['z'])).toBeUndefined();
    expect(h.cache.resets).toBeGreaterThanOrEqual(2);
    h.cache.stop();
  });

  it('a bulk read fills it only when it is as new as everything heard', () => {
    const h = harness();
    h.cache.start();
    h.answer();
    const readAt = h.seq;
    // A change heard after the read was made but before its reply arrived.
    h.claim('x', 'w-1', 'cw', 2);
    h.cache.fill(readAt, ['x', 'y'], [fields('tab-a', 'ca', 1), fields('tab-a', 'ca', 1)]);
    expect(h.cache.lookup(['x'])).toMatchObject([fields('w-1', 'cw', 2)]);
    expect(h.cache.lookup(['y'])).toBeUndefined();
    // A read that already reflects two changes not heard yet fills it; the older one, arriving late, does not roll it back.
    h.cache.fill(h.seq + 2, ['y'], [fields('tab-b', 'cb', 3)]);
    h.claim('y', 'tab-b', 'cb-old', 2);
    expect(h.cache.lookup(['y'])).toMatchObject([fields('tab-b', 'cb', 3)]);
    h.cache.stop();
  });

  it("its own script's change applies at once and is not undone by older news", () => {
    const h = harness();
    h.cache.start();
    h.answer();
    h.claim('x', 'tab-a', 'ca', 1);
    // This process transferred x (change 3); change 2 (someone else's, older) arrives after the reply.
    h.cache.changed('x', fields('w-1', 'cw', 3), h.seq + 2);
    h.claim('x', 'tab-a', 'ca2', 2);
    expect(h.cache.lookup(['x'])).toMatchObject([fields('w-1', 'cw', 3)]);
    h.claim('x', 'w-1', 'cw', 3);
    expect(h.cache.lookup(['x'])).toMatchObject([fields('w-1', 'cw', 3)]);
    h.cache.stop();
  });

  it('a lost connection empties it until the next probe comes back', () => {
    const h = harness();
    h.cache.start();
    h.answer();
    h.claim('x', 'tab-a', 'ca', 1);
    h.cache.reset();
    expect(h.cache.lookup(['x'])).toBeUndefined();
    h.cache.fill(h.seq, ['x'], [fields('tab-a', 'ca', 1)]);
    expect(h.cache.lookup(['x'])).toBeUndefined();
    h.cache.stop();
  });
});
