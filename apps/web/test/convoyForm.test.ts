import { describe, expect, it } from 'vitest';
import { buildConvoyPlan, disbandedPlan, freeConvoyId, reroutedPlan, type ConvoyWorld } from '../src/convoy-panel/convoyForm';

const positions: Record<string, [number, number, number]> = { a: [0, 0, 100], b: [30, 0, 100], c: [60, 0, 100] };
const world: ConvoyWorld = { position: (id) => positions[id], convoyIds: () => ['convoy-1'] };

describe('convoy plans from the panel', () => {
  it('starts the route at the leader and fills the paper defaults', () => {
    const plan = buildConvoyPlan({ members: ['a', 'b', 'c'], leaderId: 'b', route: [[500, 0, 200], [900, 300, 200]], speed: 30 }, world);
    expect(plan).toMatchObject({ id: 'convoy-2', leaderId: 'b', revision: 0, status: 'enroute', speed: 30, params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30, coupling: 'mean' } });
    expect(plan.route).toEqual([[30, 0, 100], [500, 0, 200], [900, 300, 200]]);
    expect(plan.nominalRoute).toEqual(plan.route);
    expect(freeConvoyId({ position: () => undefined, convoyIds: () => [] })).toBe('convoy-1');
  });

  it('names the field and its limit', () => {
    const base = { members: ['a', 'b'], route: [[500, 0, 200]] as [number, number, number][], speed: 30 };
    expect(() => buildConvoyPlan({ ...base, members: ['a'] }, world)).toThrow(/^formConvoy: members: a convoy needs at least 2 members/);
    expect(() => buildConvoyPlan({ ...base, members: ['a', 'x'] }, world)).toThrow("formConvoy: members: no agent 'x'");
    expect(() => buildConvoyPlan({ ...base, leaderId: 'c' }, world)).toThrow("formConvoy: leaderId: 'c' is not one of the members");
    expect(() => buildConvoyPlan({ ...base, route: [] }, world)).toThrow(/^formConvoy: route: must be 1 to 200 waypoints/);
    expect(() => buildConvoyPlan({ ...base, route: [[0, 0, 1]] }, world)).toThrow('formConvoy: route.0.2: must be an altitude in metres from 5 to 3000, got 1');
    expect(() => buildConvoyPlan({ ...base, speed: 0 }, world)).toThrow('formConvoy: speed: must be m/s from 1 to 150, got 0');
    expect(() => buildConvoyPlan({ ...base, params: { sigma: 60 } }, world)).toThrow('formConvoy: params.spacing: must be below sigma (60 m) or neighbours never see each other, got 80');
    expect(() => buildConvoyPlan({ ...base, params: { minSeparation: 90 } }, world)).toThrow('formConvoy: params.minSeparation: must be below spacing (80 m), got 90');
    expect(() => buildConvoyPlan({ ...base, params: { beta: Number.NaN } }, world)).toThrow('formConvoy: params.beta: must be 1/s from 0 to 20, got null');
  });

  it('re-routes from the leader with the next revision; disbands once', () => {
    const plan = buildConvoyPlan({ members: ['a', 'b'], route: [[500, 0, 200]], speed: 30 }, world);
    const next = reroutedPlan({ ...plan, revision: 4, status: 'rerouted' }, [[0, 800, 150]], world);
    expect(next).toMatchObject({ id: plan.id, revision: 5, status: 'enroute', route: [[0, 0, 100], [0, 800, 150]] });
    const gone = disbandedPlan(next);
    expect(gone).toMatchObject({ status: 'disbanded', revision: 6 });
    expect(() => disbandedPlan(gone)).toThrow(/already disbanded/);
    expect(() => reroutedPlan(gone, [[0, 0, 100]], world)).toThrow(/is disbanded/);
  });
});
