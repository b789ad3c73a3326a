import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import type { AgentCommand, AgentState, ConvoyPlan, NoFlyZone, SarOperation, Vec3 } from '@cam/protocol';
import { DEFAULT_WORLD } from '@cam/protocol';
import { enuToGeodetic } from '@cam/sim';
import { runScenario } from '../src/runner/inprocess';
import { loadScenario } from '../src/scenario/load';
import { ConvoyService } from '../src/services/convoy';
import type { ServiceBus } from '../src/services/bus';

/** A recording bus for unit tests of the convoy service alone: a fixed leader state, publications kept in order. */
class RecordingBus implements ServiceBus {
  readonly ownerId = 'test';
  readonly origin = DEFAULT_WORLD.origin;
  readonly plans: ConvoyPlan[] = [];
  readonly commands: AgentCommand[] = [];
  readonly warnings: string[] = [];
  leader: AgentState = { id: 'l', seq: 0, t: 0, position: [-3000, 0, 300], velocity: [40, 0, 0], attitude: [0, 0, 0], mode: 'convoy' };
  now = () => 0;
  state = (id: string) => (id === 'l' ? this.leader : undefined);
  publishConvoyPlan = (p: ConvoyPlan) => void this.plans.push(p);
  publishNoFlyZone = (_z: NoFlyZone) => {};
  publishSarOperation = (_o: SarOperation) => {};
  sendCommand = (c: AgentCommand) => void this.commands.push(c);
  warn = (m: string) => void this.warnings.push(m);
}

const circleZone = (id: string, east: number, radius: number, active = true): NoFlyZone => {
  const c = enuToGeodetic([east, 0, 0], DEFAULT_WORLD.origin);
  return { id, area: { kind: 'circle', center: { lat: c.lat, lon: c.lon }, radius }, floor: 0, ceiling: 1000, active };
};

describe('convoy service', () => {
  const route: Vec3[] = [[-3000, 0, 300], [3000, 0, 300]];

  it('forms a convoy, reroutes around a zone ahead, ignores one elsewhere, and returns to nominal when it is lifted', () => {
    const bus = new RecordingBus();
    const svc = new ConvoyService(bus, { buffer: 150 });
    svc.form({ id: 'c', leaderId: 'l', members: ['l', 'f1', 'f2'], route, speed: 40 });
    expect(bus.plans[0]).toMatchObject({ revision: 0, status: 'enroute', route });
    expect(bus.commands.map((c) => [c.agentId, c.command])).toEqual(['l', 'f1', 'f2'].map((id) => [id, { kind: 'convoy', convoyId: 'c' }]));

    const north = enuToGeodetic([0, 2000, 0], DEFAULT_WORLD.origin);
    svc.onZone({ ...circleZone('far', 0, 100), area: { kind: 'circle', center: { lat: north.lat, lon: north.lon }, radius: 100 } });
    expect(bus.plans).toHaveLength(1); // off the route: no new plan

    svc.onZone(circleZone('z', 0, 250));
    const rerouted = bus.plans[1];
    expect(rerouted).toMatchObject({ revision: 1, status: 'rerouted', avoiding: ['z'], nominalRoute: route });
    expect(Math.max(...rerouted.route.map((p) => Math.abs(p[1])))).toBeGreaterThan(390);

    // The same zone again (the hub echoes it) changes nothing.
    svc.onZone(circleZone('z', 0, 250));
    expect(bus.plans).toHaveLength(2);

    bus.leader = { ...bus.leader, position: [-1000, 0, 300] };
    svc.onZone(circleZone('z', 0, 250, false));
    const back = bus.plans[2];
    expect(back).toMatchObject({ revision: 2, status: 'enroute', avoiding: [] });
    expect(back.route).toEqual([[-1000, 0, 300], [3000, 0, 300]]);
  });

  it('rejects a convoy whose leader is not a member, naming it', () => {
    const svc = new ConvoyService(new RecordingBus(), { buffer: 100 });
    expect(() => svc.form({ id: 'c', leaderId: 'x', members: ['a'], route, speed: 30 })).toThrow(/leader x is not a member/);
  });
});

describe('the closures scenario (YAML), headless', () => {
  it('flies around a polygon that stays, drops the detour of a circle lifted before it is reached, with no intrusion', async () => {
    const scenario = await loadScenario(fileURLToPath(new URL('../../../scenarios/convoy-closures.yaml', import.meta.url)));
    const { report } = runScenario(scenario);
    const convoy = report.convoys[0];
    const avoiding = convoy.route.replans.map((p) => p.avoiding.join('+'));
    expect(avoiding).toEqual(['', 'crane', 'closure-east+crane', 'closure-east', 'closure-east']);
    expect(convoy.status).toBe('arrived');
    expect(report.intrusions.count).toBe(0);
    expect(report.zones.find((z) => z.id === 'closure-east')!.minClearance!).toBeGreaterThan(0);
    expect(convoy.minSeparation!.value).toBeGreaterThanOrEqual(convoy.params.minSeparation);
  });
});
