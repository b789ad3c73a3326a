import { describe, expect, it } from 'vitest';
import type { AgentCommand, AgentState, ConflictAdvisory, ConvoyPlan, VehicleType } from '@cam/protocol';
import { DEFAULT_CONVOY_PARAMS } from '@cam/sim';
import type { ServiceBus } from '../src/services/bus';
import { ConflictService, type ConflictServiceOptions } from '../src/services/conflicts';

// The conflict service against an in-memory bus: what it commands, what it advises, and whom it leaves alone.

class Bus implements ServiceBus {
  readonly ownerId = 'conflicts';
  readonly origin = { lat: 37.7786, lon: -122.3893 };
  readonly commands: AgentCommand[] = [];
  t = 0;
  now(): number {
    return this.t;
  }
  state(): AgentState | undefined {
    return undefined;
  }
  publishConvoyPlan(): void {}
  publishNoFlyZone(): void {}
  publishSarOperation(): void {}
  sendCommand(c: AgentCommand): void {
    this.commands.push(c);
  }
  warn(m: string): void {
    throw new Error(m);
  }
}

const OPTIONS: ConflictServiceOptions = { rpz: 30, hpz: 10, lookahead: 30, resolve: 'horizontal', types: ['quadrotor'], resofach: 1.1, resofacv: 1.1, period: 1 };

const view = (id: string, type: VehicleType, position: [number, number, number], velocity: [number, number, number]) => ({
  id,
  type,
  state: { id, seq: 0, t: 0, position, velocity, attitude: [0, 0, 0] as [number, number, number], mode: 'waypoint' as const },
});

describe('ConflictService', () => {
  it('commands both quadrotors of a head-on pair to the right, advises, then sends them back to their routes', () => {
    const bus = new Bus();
    const advisories: ConflictAdvisory[] = [];
    const svc = new ConflictService(bus, OPTIONS, (a) => advisories.push(a));
    svc.track('a', { kind: 'waypoints', waypoints: [[500, 0, 100], [2000, 0, 100]] }, 'scenario');
    svc.track('b', { kind: 'waypoints', waypoints: [[-1000, 0, 100]] }, 'scenario');
    svc.tick([view('a', 'quadrotor', [0, 0, 100], [10, 0, 0]), view('b', 'quadrotor', [400, 0, 100], [-10, 0, 0])]);
    expect(advisories).toHaveLength(1);
    expect(advisories[0].conflicts).toEqual([{ a: 'a', b: 'b', tcpa: 20, dcpa: 0, tin: 20 - 1.5, tout: 20 + 1.5, loss: false }]);
    expect(bus.commands.map((c) => [c.agentId, c.command.kind, c.issuedBy])).toEqual([['a', 'velocity', 'conflicts'], ['b', 'velocity', 'conflicts']]);
    const va = bus.commands[0].command.kind === 'velocity' ? bus.commands[0].command.velocity : null;
    expect(va![1]).toBeLessThan(0);
    expect(advisories[0].resolutions.map((r) => r.against)).toEqual([['b'], ['a']]);
    // not due yet: no second cycle within the period
    bus.t = 0.5;
    expect(svc.tick([])).toBeNull();
    // later: they have passed each other, 40 m apart sideways and diverging
    bus.t = 30;
    bus.commands.length = 0;
    const after = svc.tick([view('a', 'quadrotor', [700, -20, 100], [10, -1, 0]), view('b', 'quadrotor', [-300, 20, 100], [-10, 1, 0])])!;
    expect(after.resuming).toEqual(['a', 'b']);
    expect(after.conflicts).toEqual([]);
    expect(bus.commands).toEqual([
      { agentId: 'a', command: { kind: 'waypoints', waypoints: [[2000, 0, 100]] }, issuedBy: 'conflicts' },
      { agentId: 'b', command: { kind: 'waypoints', waypoints: [[-1000, 0, 100]] }, issuedBy: 'conflicts' },
    ]);
    // the advisory above (no conflicts left) was the last: silence until a new conflict
    bus.t = 31;
    expect(svc.tick([view('a', 'quadrotor', [710, -20, 100], [10, 0, 0])])).toBeNull();
  });

  it('leaves convoy members and types that did not opt in alone, and skips pairs inside one convoy', () => {
    const bus = new Bus();
    const advisories: ConflictAdvisory[] = [];
    const svc = new ConflictService(bus, OPTIONS, (a) => advisories.push(a));
    const plan: ConvoyPlan = {
      id: 'c1', leaderId: 't1', members: ['t1', 't2'], nominalRoute: [[0, 0, 100], [5000, 0, 100]], route: [[0, 0, 100], [5000, 0, 100]],
      revision: 0, params: { ...DEFAULT_CONVOY_PARAMS }, speed: 30, status: 'enroute',
    };
    svc.onConvoyPlan(plan);
    svc.tick([
      view('t1', 'quadrotor', [0, 0, 100], [30, 0, 0]),
      view('t2', 'quadrotor', [-20, 0, 100], [30, 0, 0]), // 20 m behind its leader: inside rpz, but one convoy
      view('q', 'quadrotor', [900, 0, 100], [-10, 0, 0]), // head-on into the convoy
      view('v', 'vtol', [900, 200, 100], [0, -10, 0]), // a VTOL: did not opt in
    ]);
    const pairs = advisories[0].conflicts.map((c) => `${c.a}-${c.b}`);
    expect(pairs).toContain('q-t1');
    expect(pairs).not.toContain('t1-t2');
    expect(new Set(bus.commands.map((c) => c.agentId))).toEqual(new Set(['q']));
    expect(advisories[0].resolutions[0].against).toEqual(expect.arrayContaining(['t1', 't2']));
  });

  it('with resolve off it advises and never commands', () => {
    const bus = new Bus();
    const advisories: ConflictAdvisory[] = [];
    const svc = new ConflictService(bus, { ...OPTIONS, resolve: 'off' }, (a) => advisories.push(a));
    svc.tick([view('a', 'quadrotor', [0, 0, 100], [10, 0, 0]), view('b', 'quadrotor', [20, 0, 100], [0, 0, 0])]);
    expect(advisories[0].conflicts[0].loss).toBe(true);
    expect(advisories[0].resolutions).toEqual([]);
    expect(bus.commands).toEqual([]);
  });
});
