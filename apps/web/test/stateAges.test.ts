import { describe, expect, it } from 'vitest';
import { encodeStateFrame } from '@cam/protocol';
import { StateFrames } from '@cam/client';
import { StateAges } from '../src/cockpit/stateAges';
import { AgentStore } from '../src/store';

// The inspector's "age of the last state" must see arrivals whether a state replaces the record's
// state object (JSON) or is written into it in place (compact frames).
describe('StateAges', () => {
  const state = (seq: number) => ({ id: 'r-1', seq, t: seq * 0.1, position: [seq, 0, 50] as [number, number, number], velocity: [0, 0, 0] as [number, number, number], attitude: [0, 0, 0] as [number, number, number], mode: 'hold' as const });
  const announcement = { id: 'r-1', type: 'quadrotor' as const, ownerId: 'other', ownerKind: 'tab' as const, name: 'R1', handle: 5, state: state(0) };

  it('counts a JSON state and a compact frame written in place as arrivals, and ages between them', () => {
    const store = new AgentStore('me');
    store.announce(announcement, 1, 0);
    const frames = new StateFrames();
    frames.announced(announcement);
    const ages = new StateAges();
    ages.watch('r-1', 0);
    ages.tick(store, 0);
    expect(ages.age('r-1', 0)).toBe(0);
    ages.tick(store, 2_000);
    expect(ages.age('r-1', 2_000)).toBe(2); // nothing new since 0

    store.applyState(state(1), 2_000);
    ages.tick(store, 2_500);
    expect(ages.age('r-1', 3_000)).toBeCloseTo(0.5);

    const f = frames.decode(encodeStateFrame([state(2)], () => 5, 1, 0))!;
    store.applyFrameState(f, 0, 4_000);
    ages.tick(store, 4_000);
    expect(ages.age('r-1', 4_000)).toBe(0);
    const g = frames.decode(encodeStateFrame([state(3)], () => 5, 1, 0))!;
    const before = store.get('r-1')!.state;
    store.applyFrameState(g, 0, 6_000);
    expect(store.get('r-1')!.state).toBe(before); // written in place
    ages.tick(store, 6_000);
    expect(ages.age('r-1', 7_000)).toBeCloseTo(1);
  });
});
