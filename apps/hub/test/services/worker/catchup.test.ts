import { describe, expect, it } from 'vitest';
import type { AgentSnapshot } from '@cam/protocol';
import { AgentHost } from '@cam/sim';
import { catchUp, snapshotAge } from '@cam/services';
import { placeAgents } from '../../../src/cam/handover/placement';

// Unit tests of the two pure rules of the hand-over: how far an adopter flies an old snapshot, and
// which worker gets which agent.

function cruising(): AgentSnapshot {
  // An agent some way along a route east, at cruise speed: the last state its owner published.
  const host = new AgentHost({ dt: 0.02 });
  host.spawn({ id: 'vtol-1', type: 'vtol', position: [0, 0, 100] });
  host.command('vtol-1', { kind: 'waypoints', waypoints: [[2_000, 0, 100]], speed: 20 });
  for (let i = 0; i < 500; i++) host.step();
  const snap = host.snapshot('vtol-1')!;
  return {
    announcement: { id: 'vtol-1', type: 'vtol', ownerId: 'worker-1', ownerKind: 'worker', name: 'VTOL 1', state: snap.state, epoch: 2 },
    state: snap.state,
    ...(snap.command ? { command: snap.command } : {}),
    receivedAt: 1_000_000,
  };
}

describe('catch-up of an adopted snapshot', () => {
  it('flies the agent on under its command for the age of the state, as an owner that never stopped would', () => {
    const snapshot = cruising();
    const { snapshot: flown, flownSeconds } = catchUp(snapshot, 1, 0.02);
    expect(flownSeconds).toBeCloseTo(1, 9);
    // The same agent adopted and stepped one second by hand lands on the same state, bit for bit.
    const reference = new AgentHost({ dt: 0.02 });
    reference.adopt(snapshot);
    for (let i = 0; i < 50; i++) reference.step();
    expect(flown.state.position).toEqual(reference.state('vtol-1')!.position);
    const dx = flown.state.position[0] - snapshot.state.position[0];
    expect(dx).toBeGreaterThan(15);
    expect(dx).toBeLessThan(25);
    expect(flown.state.seq).toBe(snapshot.state.seq);
    expect(flown.command?.kind).toBe('waypoints');
    expect(flown.announcement.epoch).toBe(2);
  });

  it('leaves a fresh snapshot alone and caps a very old one', () => {
    const snapshot = cruising();
    expect(catchUp(snapshot, 0.001, 0.02).snapshot).toBe(snapshot);
    const capped = catchUp(snapshot, 3_600, 0.02, 2);
    expect(capped.flownSeconds).toBeCloseTo(2, 9);
    expect(catchUp(snapshot, -5, 0.02).flownSeconds).toBe(0);
  });

  it('measures the age from the hub time of the state, or the hand-over time without one', () => {
    const snapshot = cruising();
    expect(snapshotAge(snapshot, 1_000_250, 0)).toBeCloseTo(0.25, 9);
    expect(snapshotAge({ ...snapshot, receivedAt: undefined }, 5_500, 5_000)).toBeCloseTo(0.5, 9);
    expect(snapshotAge(snapshot, 999_000, 0)).toBe(0);
  });
});

describe('placement of adopted agents', () => {
  it('spreads a burst by free capacity and never past a worker\'s capacity', () => {
    const ids = Array.from({ length: 9 }, (_, i) => `a${i}`);
    const { assigned, unplaced } = placeAgents(ids, [
      { connectionId: 'w1', capacity: 10, load: 6 },
      { connectionId: 'w2', capacity: 10, load: 0 },
      { connectionId: 'w3', capacity: 2, load: 2 },
    ]);
    expect(unplaced).toEqual([]);
    // w2 takes agents until its free room equals w1's (4), then they alternate.
    expect(assigned.get('w2')).toHaveLength(7);
    expect(assigned.get('w1')).toHaveLength(2);
    expect(assigned.has('w3')).toBe(false);
  });

  it('leaves what does not fit unplaced (the hub holds it)', () => {
    const { assigned, unplaced } = placeAgents(['a', 'b', 'c'], [{ connectionId: 'w1', capacity: 1, load: 0 }]);
    expect(assigned.get('w1')).toEqual(['a']);
    expect(unplaced).toEqual(['b', 'c']);
    expect(placeAgents(['x'], []).unplaced).toEqual(['x']);
  });
});
