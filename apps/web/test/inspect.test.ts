import { describe, expect, it } from 'vitest';
import { DEFAULT_WORLD, type AgentAnnouncement, type ConvoyPlan } from '@cam/protocol';
import { headingDeg, inspect } from '../src/cockpit/inspect';
import { AgentStore } from '../src/store';

function announce(store: AgentStore, id: string, position: [number, number, number], velocity: [number, number, number] = [0, 0, 0]): void {
  const a: AgentAnnouncement = { id, type: 'vtol', ownerId: 'tab-other', ownerKind: 'worker', name: id, state: { id, seq: 1, t: 2, position, velocity, attitude: [0, 0, 0], mode: 'convoy' } };
  store.announce(a, 3, 0);
}

describe('inspector values', () => {
  it('headings are degrees clockwise from north, none while hovering', () => {
    expect(headingDeg([0, 10, 0])).toBeCloseTo(0);
    expect(headingDeg([10, 0, 0])).toBeCloseTo(90);
    expect(headingDeg([0, -10, 0])).toBeCloseTo(180);
    expect(headingDeg([-10, 0, 0])).toBeCloseTo(270);
    expect(headingDeg([0.1, 0.1, 5])).toBeUndefined();
  });

  it('a convoy member: role, and neighbours within sigma nearest first', () => {
    const store = new AgentStore('tab-me');
    announce(store, 'a', [0, 0, 100], [3, 4, -1]);
    announce(store, 'b', [100, 0, 100]);
    announce(store, 'c', [0, 40, 100]);
    announce(store, 'd', [300, 0, 100]);
    const plan: ConvoyPlan = {
      id: 'k', leaderId: 'b', members: ['a', 'b', 'c', 'd'], nominalRoute: [[0, 0, 100], [1000, 0, 100]], route: [[0, 0, 100], [1000, 0, 100]],
      revision: 0, params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30 }, speed: 20, status: 'enroute',
    };
    const i = inspect(store.get('a')!, store, [plan], DEFAULT_WORLD.origin, 0.4);
    expect(i).toMatchObject({ ownerId: 'tab-other', ownerKind: 'worker', owned: false, mode: 'convoy', epoch: 3, ageS: 0.4, stateT: 2, speed: Math.hypot(3, 4, 1), groundSpeed: 5, climbRate: -1 });
    expect(i.convoy).toEqual({ id: 'k', role: 'member', status: 'enroute', sigma: 250, neighbours: [{ id: 'c', distance: 40 }, { id: 'b', distance: 100 }] });
    expect(i.geodetic.lat).toBeCloseTo(DEFAULT_WORLD.origin.lat, 6);
    expect(i.geodetic.alt).toBeCloseTo(100, 1);
    expect(inspect(store.get('b')!, store, [plan], DEFAULT_WORLD.origin, 0).convoy?.role).toBe('leader');
    expect(inspect(store.get('a')!, store, [{ ...plan, status: 'disbanded' }], DEFAULT_WORLD.origin, 0).convoy).toBeUndefined();
  });
});
