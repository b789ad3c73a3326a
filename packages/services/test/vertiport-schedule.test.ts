import { describe, expect, it } from 'vitest';
import { rng } from '@cam/testing';
import { FcfsScheduler } from '../src/vertiports/fcfs';
import { RollingHorizonScheduler } from '../src/vertiports/rollingHorizon';
import { overlaps, type Slot, type SlotRequestInput, type SlotScheduler } from '../src/vertiports/schedule';

// Slot assignment: FCFS order, pad occupancy, cancellations, late arrivals, groups, and the invariant that
// no two slots share a pad at once, under a seeded stream of requests for both policies.

const pads = (n: number) => Array.from({ length: n }, (_, i) => ({ id: `p${i + 1}` }));
const landing = (requestId: string, eta: number, occupancy = 90, extra: Partial<SlotRequestInput> = {}): SlotRequestInput => ({
  requestId, agentId: `a-${requestId}`, operation: 'landing', eta, occupancy, ...extra,
});
const departure = (requestId: string, eta: number, occupancy = 60): SlotRequestInput => ({ requestId, agentId: `a-${requestId}`, operation: 'departure', eta, occupancy });
const at = (s: SlotScheduler, id: string) => {
  const slot = s.slot(id);
  if (!slot) throw new Error(`no slot for ${id}`);
  return [slot.padId, slot.start, slot.end] as const;
};
const totalDelay = (s: SlotScheduler) => s.slots().reduce((sum, x) => sum + (x.start - x.eta), 0);

describe('FCFS', () => {
  it('serves requests in the order they came: slot = max(eta, the pad\'s last release)', () => {
    const s = new FcfsScheduler(pads(1));
    s.request(landing('a', 100), 0);
    s.request(landing('b', 50), 0); // earlier eta, but asked second
    s.request(departure('c', 400), 0);
    expect(at(s, 'a')).toEqual(['p1', 100, 190]);
    expect(at(s, 'b')).toEqual(['p1', 190, 280]);
    expect(at(s, 'c')).toEqual(['p1', 400, 460]);
    expect(s.slots().every((x) => x.frozen)).toBe(true);
  });

  it('takes the pad that frees soonest and never fills a gap before a pad\'s last slot', () => {
    const s = new FcfsScheduler(pads(2));
    s.request(landing('a', 0), 0);
    s.request(landing('b', 10), 0);
    s.request(landing('c', 500), 0);
    // p1 [0, 90), p2 [10, 100); c at 500 on p1; d (eta 100) fits before c on p1 but FCFS appends: p2 at 100.
    s.request(landing('d', 95), 0);
    s.request(landing('e', 100), 0);
    expect(at(s, 'c')).toEqual(['p1', 500, 590]);
    expect(at(s, 'd')).toEqual(['p2', 100, 190]);
    expect(at(s, 'e')).toEqual(['p2', 190, 280]);
  });

  it('never starts a slot in the past', () => {
    const s = new FcfsScheduler(pads(1));
    s.request(landing('a', 10), 300);
    expect(at(s, 'a')).toEqual(['p1', 300, 390]);
  });

  it('frees a cancelled slot: the next request starts where the pad\'s last remaining slot ends', () => {
    const s = new FcfsScheduler(pads(1));
    s.request(landing('a', 0), 0);
    s.request(landing('b', 0), 0);
    s.cancel('b', 0);
    expect(s.slot('b')).toBeUndefined();
    s.request(landing('c', 0), 0);
    expect(at(s, 'c')).toEqual(['p1', 90, 180]);
  });

  it('a late arrival gives up its slot and is assigned anew behind everyone scheduled', () => {
    const s = new FcfsScheduler(pads(1));
    s.request(landing('a', 100), 0);
    s.request(landing('b', 150), 0);
    const [late] = s.request(landing('a', 130), 50);
    expect(late).toMatchObject({ requestId: 'a', padId: 'p1', start: 280, end: 370, revision: 1 });
    expect(overlaps(s.slots())).toEqual([]);
  });

  it('gives a group consecutive slots once every member has asked', () => {
    const s = new FcfsScheduler(pads(2));
    expect(s.request(landing('c1', 100, 90, { group: { id: 'convoy', size: 3 } }), 0)).toEqual([]);
    s.request(landing('c2', 102, 90, { group: { id: 'convoy', size: 3 } }), 0);
    expect(s.waiting().sort()).toEqual(['c1', 'c2']);
    s.request(landing('x', 101), 0); // asks before the group is complete, so goes first
    const group = s.request(landing('c3', 104, 90, { group: { id: 'convoy', size: 3 } }), 0);
    expect(group.map((g) => g.requestId)).toEqual(['c1', 'c2', 'c3']);
    const starts = group.map((g) => g.start);
    expect(starts).toEqual([...starts].sort((a, b) => a - b));
    expect(at(s, 'x')).toEqual(['p1', 101, 191]);
    expect(s.waiting()).toEqual([]);
    expect(overlaps(s.slots())).toEqual([]);
  });
});

describe('rolling horizon', () => {
  it('sequences open requests by least total delay (here: eta order, which FCFS does not keep)', () => {
    const fcfs = new FcfsScheduler(pads(1));
    const rh = new RollingHorizonScheduler(pads(1), { horizon: 60 });
    for (const s of [fcfs, rh]) {
      s.request(landing('far', 600), 0);
      s.request(landing('near', 300), 0);
    }
    expect(at(fcfs, 'near')).toEqual(['p1', 690, 780]);
    expect(at(rh, 'near')).toEqual(['p1', 300, 390]);
    expect(at(rh, 'far')).toEqual(['p1', 600, 690]);
    expect(totalDelay(rh)).toBeLessThan(totalDelay(fcfs));
  });

  it('puts a short departure before a long landing when that saves delay (a shift from eta order)', () => {
    const rh = new RollingHorizonScheduler(pads(1), { horizon: 10 });
    rh.request(landing('blocker', 200, 100), 0); // p1 [200, 300)
    rh.request(landing('land', 250, 90), 0);
    rh.request(departure('dep', 260, 30), 0);
    // eta order: land 300-390, dep 390-420: delay 50 + 130 = 180; swapped: dep 300-330, land 330-420: 40 + 80 = 120.
    expect(at(rh, 'dep')).toEqual(['p1', 300, 330]);
    expect(at(rh, 'land')).toEqual(['p1', 330, 420]);
  });

  it('freezes a slot once its start is within the horizon and never moves it again', () => {
    const rh = new RollingHorizonScheduler(pads(1), { horizon: 120 });
    rh.request(landing('a', 500), 0);
    expect(rh.slot('a')?.frozen).toBe(false);
    const frozen = rh.tick(400);
    expect(frozen.map((f) => [f.requestId, f.frozen])).toEqual([['a', true]]);
    // An earlier arrival cannot take a frozen slot's time.
    rh.request(landing('b', 450), 400);
    expect(at(rh, 'a')).toEqual(['p1', 500, 590]);
    expect(at(rh, 'b')).toEqual(['p1', 590, 680]);
  });

  it('moves open slots earlier when a slot is cancelled, and revises them', () => {
    const rh = new RollingHorizonScheduler(pads(1), { horizon: 10 });
    rh.request(landing('a', 100), 0);
    rh.request(landing('b', 100), 0);
    expect(at(rh, 'b')).toEqual(['p1', 190, 280]);
    const changed = rh.cancel('a', 0);
    expect(changed.map((c) => [c.requestId, c.start, c.revision])).toEqual([['b', 100, 1]]);
  });

  it('a late arrival gives up even a frozen slot and is sequenced again; the gap is used by others', () => {
    const rh = new RollingHorizonScheduler(pads(1), { horizon: 100 });
    rh.request(landing('a', 100), 0); // frozen at once (starts within 100 s)
    rh.request(landing('b', 200), 0);
    expect(at(rh, 'b')).toEqual(['p1', 200, 290]);
    rh.request(landing('a', 260), 50);
    expect(at(rh, 'a')).toEqual(['p1', 290, 380]);
    expect(rh.slot('a')?.revision).toBe(1);
    expect(overlaps(rh.slots())).toEqual([]);
  });

  it('gives a group consecutive slots: no other slot starts between its first and last member', () => {
    const rh = new RollingHorizonScheduler(pads(2), { horizon: 10 });
    rh.request(landing('x', 101), 0);
    for (const id of ['c1', 'c2', 'c3']) rh.request(landing(id, 100, 90, { group: { id: 'convoy', size: 3 } }), 0);
    const group = ['c1', 'c2', 'c3'].map((id) => rh.slot(id)!);
    const first = Math.min(...group.map((g) => g.start));
    const last = Math.max(...group.map((g) => g.start));
    const x = rh.slot('x')!;
    expect(x.start <= first || x.start >= last).toBe(true);
    expect(overlaps(rh.slots())).toEqual([]);
  });
});

describe.each([
  ['fcfs', () => new FcfsScheduler(pads(3))],
  ['rolling-horizon', () => new RollingHorizonScheduler(pads(3), { horizon: 120 })],
] as const)('%s under a seeded stream of requests, cancellations and late arrivals', (_name, make) => {
  it.each([1, 2, 3, 4, 5])('never puts two slots on one pad at once, never before eta, never moves a frozen slot (seed %i)', (seed) => {
    const random = rng(seed);
    const s: SlotScheduler = make();
    const frozen = new Map<string, Slot>();
    const live = new Set<string>();
    let now = 0;
    for (let i = 0; i < 400; i++) {
      now += random() * 20;
      const roll = random();
      if (roll < 0.1 && live.size > 0) {
        const id = [...live][Math.floor(random() * live.size)];
        s.cancel(id, now);
        live.delete(id);
        frozen.delete(id);
      } else if (roll < 0.2 && live.size > 0) {
        const id = [...live][Math.floor(random() * live.size)];
        const old = s.slot(id);
        if (old && old.start > now) {
          // A late arrival: a new eta after the slot it had.
          s.request(landing(id, old.start + 30 + random() * 60), now);
          frozen.delete(id);
        }
      } else {
        const id = `r${i}`;
        const op = random() < 0.5 ? landing(id, now + 60 + random() * 400) : departure(id, now + random() * 300);
        s.request(op, now);
        live.add(id);
      }
      s.tick(now);
      // Plain checks (one expect per step): the run makes thousands of them.
      const slots = s.slots();
      const problems = overlaps(slots);
      for (const x of slots) {
        if (x.start < x.eta) problems.push(`${x.requestId} starts before its eta`);
        if (!(x.end > x.start)) problems.push(`${x.requestId} has an empty slot`);
        const f = frozen.get(x.requestId);
        if (f && (f.padId !== x.padId || f.start !== x.start)) problems.push(`${x.requestId} moved after it froze`);
        if (x.frozen) frozen.set(x.requestId, x);
      }
      if (problems.length > 0) expect(problems, `step ${i}`).toEqual([]);
      s.forget(now - 600);
    }
  });
});

describe('both policies on one batch of requests', () => {
  it('rolling horizon\'s total delay is no worse than FCFS\'s on seeded batches', () => {
    for (let seed = 1; seed <= 20; seed++) {
      const random = rng(seed);
      const fcfs = new FcfsScheduler(pads(2));
      const rh = new RollingHorizonScheduler(pads(2), { horizon: 30 });
      const requests = Array.from({ length: 12 }, (_, i) => (random() < 0.6 ? landing(`r${i}`, random() * 600) : departure(`r${i}`, random() * 600, 45)));
      for (const r of requests) {
        fcfs.request(r, 0);
        rh.request(r, 0);
      }
      expect(totalDelay(rh), `seed ${seed}`).toBeLessThanOrEqual(totalDelay(fcfs) + 1e-6);
    }
  });
});
