import type { AgentSnapshot, AgentState, Command, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';

const announce = (state: AgentState, type: 'vtol' | 'quadrotor'): AgentSnapshot['announcement'] => ({
  id: state.id,
  type,
  ownerId: 'tab-1',
  ownerKind: 'tab',
  name: state.id,
  state,
  epoch: 3,
});

describe('AgentHost: time', () => {
  it('runs whole ticks from an accumulator and keeps the remainder', () => {
    const host = new AgentHost({ dt: 0.02 });
    expect(host.dt).toBe(0.02);
    expect(host.advance(0.05)).toBe(2);
    expect(host.advance(0.01)).toBe(1);
    expect(host.advance(0.019)).toBe(0);
    expect(host.advance(0.001)).toBe(1);
    expect(host.tick).toBe(4);
    expect(host.time).toBe(4 * 0.02);
    // 1/60 s frames: 60 frames are 50 ticks.
    let ticks = 0;
    for (let i = 0; i < 60; i++) ticks += host.advance(1 / 60);
    expect(ticks).toBe(50);
  });

  it('caps a huge elapsed time so a paused tab does not spin', () => {
    const host = new AgentHost();
    expect(host.advance(3600)).toBe(50);
    expect(() => host.advance(Number.NaN)).toThrow(/advance: elapsedSeconds/);
    expect(() => host.advance(-1)).toThrow(/advance: elapsedSeconds/);
  });
});

describe('AgentHost: agents and publication', () => {
  it('spawns with the documented default modes and returns the initial state', () => {
    const host = new AgentHost();
    const ground = host.spawn({ id: 'g', type: 'quadrotor', position: [1, 2, 0.4] });
    const air = host.spawn({ id: 'a', type: 'vtol', position: [1, 2, 80], yaw: 1 });
    expect(ground).toMatchObject({ id: 'g', seq: 0, t: 0, position: [1, 2, 0.4], velocity: [0, 0, 0], mode: 'landed' });
    expect(air).toMatchObject({ mode: 'hold', attitude: [0, 0, 1] });
    expect(host.ids()).toEqual(['g', 'a']);
    expect(host.has('a')).toBe(true);
    expect(host.typeOf('a')).toBe('vtol');
    expect(host.remove('g')).toBe(true);
    expect(host.remove('g')).toBe(false);
    expect(host.has('g')).toBe(false);
    expect(host.states().map((s) => s.id)).toEqual(['a']);
  });

  it('spreads the publications of agents spawned or adopted at once over the ticks of an interval, and keeps each agent phase through a command', () => {
    const host = new AgentHost({ dt: 0.02, publishHz: 10 }); // an interval is 5 ticks
    for (let i = 0; i < 20; i++) host.spawn({ id: `s${i}`, type: 'quadrotor', position: [i * 10, 0, 20] });
    const perTick = (n: number): number[][] => {
      const out: number[][] = [];
      for (let t = 0; t < n; t++) {
        host.step();
        out.push(host.takeDue().map((s) => Number(s.id.slice(1))));
      }
      return out;
    };
    const first = perTick(10);
    expect(first.map((ids) => ids.length)).toEqual([4, 4, 4, 4, 4, 4, 4, 4, 4, 4]);
    // Every agent published once in each interval, exactly one interval apart.
    for (let i = 0; i < 20; i++) {
      const ticks = first.flatMap((ids, t) => (ids.includes(i) ? [t] : []));
      expect(ticks).toHaveLength(2);
      expect(ticks[1] - ticks[0]).toBe(5);
    }
    // A command publishes the agent at once; its next periodic state still comes on its own tick.
    const before = first.findIndex((ids) => ids.includes(7)) % 5;
    host.command('s7', { kind: 'hold' });
    expect(host.takeDue().map((s) => s.id)).toEqual(['s7']);
    const after = perTick(5);
    expect(after.map((ids) => ids.length)).toEqual([4, 4, 4, 4, 4]);
    expect(after.findIndex((ids) => ids.includes(7))).toBe(before);

    // An adopter of many agents spreads them too (each goes out once at adoption, then on its phase).
    const adopter = new AgentHost({ dt: 0.02, publishHz: 10 });
    for (const id of host.ids()) adopter.adopt({ announcement: announce(host.state(id)!, 'quadrotor'), state: host.state(id)! });
    expect(adopter.takeDue()).toHaveLength(20);
    const adopted: number[] = [];
    for (let t = 0; t < 5; t++) {
      adopter.step();
      adopted.push(adopter.takeDue().length);
    }
    expect(adopted).toEqual([4, 4, 4, 4, 4]);
  });

  it('hands out states at publishHz, seq growing by one per published state', () => {
    const host = new AgentHost({ dt: 0.02, publishHz: 10 });
    host.spawn({ id: 'a', type: 'quadrotor', position: [0, 0, 10] });
    host.spawn({ id: 'b', type: 'quadrotor', position: [5, 0, 10] });
    expect(host.takeDue()).toEqual([]); // the initial state went out with the announcement
    const published: AgentState[] = [];
    for (let i = 0; i < 100; i++) {
      host.step();
      published.push(...host.takeDue());
    }
    const a = published.filter((s) => s.id === 'a');
    expect(a.length).toBe(20); // 2 s at 10 Hz
    expect(a.map((s) => s.seq)).toEqual(Array.from({ length: 20 }, (_, i) => i + 1));
    expect(a[1].t - a[0].t).toBeCloseTo(0.1, 12);
    expect(published.filter((s) => s.id === 'b').length).toBe(20);
  });

  it('publishes at once after a command or a mode change', () => {
    const host = new AgentHost({ publishHz: 1 });
    host.spawn({ id: 'a', type: 'quadrotor', position: [0, 0, 0] });
    host.step();
    expect(host.takeDue()).toEqual([]);
    host.command('a', { kind: 'takeoff', altitude: 5 });
    const due = host.takeDue();
    expect(due.map((s) => [s.id, s.mode, s.seq])).toEqual([['a', 'takeoff', 1]]);
    let hold: AgentState | undefined;
    for (let i = 0; i < 1000 && !hold; i++) {
      host.step();
      hold = host.takeDue().find((s) => s.mode === 'hold');
    }
    expect(hold).toBeDefined();
  });

  it('returns copies: changing a returned state does not move the agent', () => {
    const host = new AgentHost();
    const s = host.spawn({ id: 'a', type: 'quadrotor', position: [0, 0, 10] });
    s.position[0] = 999;
    host.state('a')!.position[1] = 999;
    expect(host.state('a')!.position).toEqual([0, 0, 10]);
  });
});

describe('AgentHost: hand-over', () => {
  const cases: { name: string; type: 'vtol' | 'quadrotor'; start: Vec3; command: Command }[] = [
    { name: 'quadrotor on waypoints', type: 'quadrotor', start: [0, 0, 20], command: { kind: 'waypoints', waypoints: [[30, 0, 20], [30, 30, 25], [0, 30, 20]] } },
    { name: 'VTOL on waypoints', type: 'vtol', start: [0, 0, 100], command: { kind: 'waypoints', waypoints: [[300, 0, 120], [300, 300, 150]], speed: 30 } },
    { name: 'looping quadrotor', type: 'quadrotor', start: [0, 0, 20], command: { kind: 'waypoints', waypoints: [[10, 0, 20], [10, 10, 20], [0, 10, 20]], loop: true } },
    { name: 'quadrotor taking off', type: 'quadrotor', start: [0, 0, 0], command: { kind: 'takeoff', altitude: 60 } },
    { name: 'VTOL landing', type: 'vtol', start: [0, 0, 30], command: { kind: 'land' } },
    { name: 'quadrotor under velocity control', type: 'quadrotor', start: [0, 0, 20], command: { kind: 'velocity', velocity: [3, 1, 0.5] } },
    { name: 'VTOL under attitude control', type: 'vtol', start: [0, 0, 300], command: { kind: 'attitude', attitude: [0.1, -0.05, 0.3], climbRate: 1 } },
  ];
  for (const c of cases) {
    it(`${c.name}: 10 s in one host equals 5 s + snapshot + adopt + 5 s, bit for bit`, () => {
      const one = new AgentHost();
      one.spawn({ id: 'x', type: c.type, position: c.start, yaw: 0.2 });
      one.command('x', c.command);
      for (let i = 0; i < 500; i++) one.step();

      const first = new AgentHost();
      first.spawn({ id: 'x', type: c.type, position: c.start, yaw: 0.2 });
      first.command('x', c.command);
      for (let i = 0; i < 250; i++) first.step();
      const snap = first.snapshot('x')!;
      const wire = JSON.parse(JSON.stringify(snap)) as typeof snap; // as it would travel
      const second = new AgentHost();
      second.adopt({ announcement: announce(wire.state, c.type), state: wire.state, command: wire.command });
      expect(second.state('x')!.position).toEqual(first.state('x')!.position);
      for (let i = 0; i < 250; i++) second.step();

      const a = one.state('x')!;
      const b = second.state('x')!;
      expect(b.position).toEqual(a.position);
      expect(b.velocity).toEqual(a.velocity);
      expect(b.attitude).toEqual(a.attitude);
      expect(b.mode).toBe(a.mode);
      expect(b.epoch).toBe(3);
    });
  }

  it('continues seq after adoption and publishes at once', () => {
    const first = new AgentHost();
    first.spawn({ id: 'x', type: 'quadrotor', position: [0, 0, 20] });
    for (let i = 0; i < 50; i++) {
      first.step();
      first.takeDue();
    }
    const snap = first.snapshot('x')!;
    expect(snap.state.seq).toBe(10);
    const second = new AgentHost();
    second.adopt({ announcement: announce(snap.state, 'quadrotor'), state: snap.state });
    expect(second.takeDue().map((s) => s.seq)).toEqual([11]);
    expect(second.state('x')!.mode).toBe('hold');
  });

  it('adopts from a hub snapshot holding the original waypoint list: resumes the current leg, no jump', () => {
    const wps: Vec3[] = [[100, 0, 30], [100, 100, 30], [0, 100, 30]];
    const first = new AgentHost();
    first.spawn({ id: 'x', type: 'quadrotor', position: [0, 0, 30] });
    first.command('x', { kind: 'waypoints', waypoints: wps });
    for (let i = 0; i < Math.round(15 / first.dt); i++) first.step(); // on the second leg by now
    const state = first.state('x')!;
    expect(state.position[0]).toBeGreaterThan(95);
    expect(state.position[1]).toBeGreaterThan(5);
    const second = new AgentHost();
    second.adopt({ announcement: announce(state, 'quadrotor'), state, command: { kind: 'waypoints', waypoints: wps } });
    const before = second.state('x')!;
    second.step();
    const after = second.state('x')!;
    const moved = Math.hypot(after.position[0] - before.position[0], after.position[1] - before.position[1], after.position[2] - before.position[2]);
    expect(moved).toBeLessThan(20 * second.dt); // no jump: at most flying speed for one tick
    for (let i = 0; i < Math.round(60 / second.dt) && second.state('x')!.mode !== 'hold'; i++) second.step();
    expect(second.state('x')!.mode).toBe('hold');
    const end = second.state('x')!.position;
    expect(Math.hypot(end[0] - 0, end[1] - 100, end[2] - 30)).toBeLessThan(1.5);
  });

  it('treats a finished command in a hub snapshot as finished', () => {
    const host = new AgentHost();
    const state: AgentState = { id: 'x', seq: 4, t: 12, position: [5, 5, 40], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
    host.adopt({ announcement: announce(state, 'vtol'), state, command: { kind: 'takeoff', altitude: 40 } });
    expect(host.snapshot('x')!.command).toEqual({ kind: 'hold', position: [5, 5, 40] });
    expect(() => host.adopt({ announcement: announce(state, 'vtol'), state })).toThrow(/adopt: id 'x' is already owned here/);
    expect(() => host.adopt({ announcement: announce({ ...state, id: 'y' }, 'vtol'), state })).toThrow(/adopt: state\.id 'x' differs from announcement\.id 'y'/);
    const bad = { ...state, id: 'z', position: [0, Number.NaN, 0] as Vec3 };
    expect(() => host.adopt({ announcement: announce(bad, 'vtol'), state: bad })).toThrow(/adopt: position\.1/);
    expect(host.has('z')).toBe(false);
  });
});

describe('AgentHost: bad input names the problem', () => {
  const host = new AgentHost();
  host.spawn({ id: 'ok', type: 'quadrotor', position: [0, 0, 10] });

  it('rejects bad spawns', () => {
    expect(() => host.spawn({ id: 'n', type: 'quadrotor', position: [Number.NaN, 0, 0] })).toThrow(/spawn: position\.0: .*received NaN/);
    expect(() => host.spawn({ id: 'n', type: 'quadrotor', position: [0, 0, 0], velocity: [0, Infinity, 0] })).toThrow(/spawn: velocity\.1/);
    expect(() => host.spawn({ id: 'n', type: 'helicopter' as 'vtol', position: [0, 0, 0] })).toThrow(/spawn: type/);
    expect(() => host.spawn({ id: 'has space', type: 'vtol', position: [0, 0, 0] })).toThrow(/spawn: id/);
    expect(() => host.spawn({ id: 'n', type: 'vtol', position: [0, 0] as unknown as Vec3 })).toThrow(/spawn: position/);
    expect(() => host.spawn({ id: 'ok', type: 'vtol', position: [0, 0, 0] })).toThrow(/spawn: id 'ok' is already owned here/);
    expect(host.ids()).toEqual(['ok']);
  });

  it('rejects bad commands and unknown agents', () => {
    expect(() => host.command('ghost', { kind: 'land' })).toThrow(/command: unknown agent 'ghost'/);
    expect(() => host.command('ok', { kind: 'waypoints', waypoints: [[0, Number.NaN, 0]] })).toThrow(/command for agent 'ok': waypoints\.0\.1: .*received NaN/);
    expect(() => host.command('ok', { kind: 'waypoints', waypoints: [] })).toThrow(/waypoints/);
    expect(() => host.command('ok', { kind: 'takeoff', altitude: -5 })).toThrow(/altitude/);
    expect(() => host.command('ok', { kind: 'warp' } as unknown as Command)).toThrow(/command for agent 'ok': kind/);
    expect(host.state('ok')!.mode).toBe('hold');
    host.step();
    expect(host.state('ok')!.position).toEqual([0, 0, 10]); // still flying as before
  });

  it('rejects bad convoy plans and options, and skips malformed observed states', () => {
    const plan = { id: 'c', leaderId: 'z', members: ['ok'], nominalRoute: [[0, 0, 0], [1, 0, 0]], route: [[0, 0, 0], [1, 0, 0]], revision: 0, params: { beta: 1, sigma: 100, spacing: 20, minSeparation: 5 }, speed: 10, status: 'enroute' } as const;
    expect(() => host.setConvoy(plan as never)).toThrow(/setConvoy: leaderId 'z' is not in members/);
    expect(() => host.setConvoy({ ...plan, leaderId: 'ok', params: { ...plan.params, sigma: -1 } } as never)).toThrow(/setConvoy: params\.sigma/);
    expect(() => new AgentHost({ dt: 0 })).toThrow(/dt/);
    expect(() => new AgentHost({ publishHz: Number.NaN })).toThrow(/publishHz/);
    const good: AgentState = { id: 'r', seq: 1, t: 0, position: [1, 1, 1], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
    expect(host.observe([good, { ...good, id: 'bad', position: [Number.NaN, 0, 0] }, { ...good, id: 'ok' }])).toBe(1);
  });
});
