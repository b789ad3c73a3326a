import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { WindField } from '../src/wind';

// The wind field (steady, shear, seeded gusts) and air-relative flight in AgentHost.

describe('WindField', () => {
  it('is the steady value everywhere without shear or gusts, and follows the power law with shear', () => {
    const w = new WindField({ steady: [6, -2, 0] });
    expect([...w.at([1234, -50, 300], 77)]).toEqual([6, -2, 0]);
    const sheared = new WindField({ steady: [5, 0, 0], refAltitude: 10, shear: 0.25 });
    expect(sheared.at([0, 0, 160], 0)[0]).toBeCloseTo(10, 12); // 5 * 16^0.25
    expect(sheared.at([0, 0, 0], 0)[0]).toBeCloseTo(5 * 0.1 ** 0.25, 12); // clamped at 1 m
  });

  it('gusts: seeded and repeatable, zero-mean, rms about the amplitude, varying in space and time', () => {
    const spec = { steady: [0, 0, 0] as [number, number, number], gusts: { amplitude: 3, seed: 42 } };
    const a = new WindField(spec);
    const b = new WindField(spec);
    const c = new WindField({ ...spec, gusts: { ...spec.gusts, seed: 43 } });
    let sum = 0;
    let sum2 = 0;
    let n = 0;
    let differs = 0;
    for (let i = 0; i < 4000; i++) {
      const p = [(i * 37.1) % 3000, (i * 91.7) % 3000, 100];
      const t = i * 0.73;
      const wa = a.at(p, t);
      expect([...b.at(p, t)]).toEqual([...wa]);
      if (c.at(p, t)[0] !== wa[0]) differs++;
      sum += wa[0] + wa[1];
      sum2 += wa[0] * wa[0] + wa[1] * wa[1];
      n++;
    }
    expect(differs).toBeGreaterThan(3900);
    expect(Math.abs(sum / (2 * n))).toBeLessThan(0.3);
    const rms = Math.sqrt(sum2 / n);
    expect(rms).toBeGreaterThan(2);
    expect(rms).toBeLessThan(4);
  });

  it('refuses bad specs, naming the field', () => {
    expect(() => new WindField({ steady: [Number.NaN, 0, 0] })).toThrow(/steady\.0/);
    expect(() => new WindField({ steady: [0, 0, 0], shear: 2 })).toThrow(/shear/);
    expect(() => new WindField({ steady: [0, 0, 0], gusts: { amplitude: -1, seed: 1 } })).toThrow(/gusts\.amplitude/);
    expect(() => new WindField({ steady: [0, 0, 0], gusts: { amplitude: 1, seed: 1, modes: 0 } })).toThrow(/gusts\.modes/);
  });
});

describe('air-relative flight', () => {
  it('a quadrotor hold stays put in an 8 m/s wind and drifts in one faster than it can fly', () => {
    for (const [speed, drifts] of [[8, false], [20, true]] as const) {
      const host = new AgentHost({ wind: { steady: [speed, 0, 0] } });
      host.spawn({ id: 'q', type: 'quadrotor', position: [0, 0, 50] });
      for (let i = 0; i < 60 / host.dt; i++) host.step();
      const s = host.state('q')!;
      if (drifts) {
        // max airspeed 16 m/s against 20 m/s of wind: 4 m/s downwind over the ground
        expect(s.velocity[0]).toBeCloseTo(4, 1);
        expect(s.position[0]).toBeGreaterThan(150);
      } else {
        expect(Math.hypot(s.position[0], s.position[1])).toBeLessThan(2);
        expect(Math.hypot(s.velocity[0], s.velocity[1])).toBeLessThan(0.2);
      }
    }
  });

  it('a waypoint leg in a crosswind corrects for drift and arrives', () => {
    const host = new AgentHost({ wind: { steady: [6, 0, 0], gusts: { amplitude: 1.5, seed: 3 } } });
    host.spawn({ id: 'q', type: 'quadrotor', position: [0, 0, 60] });
    host.command('q', { kind: 'waypoints', waypoints: [[0, 1000, 60]] });
    let worst = 0;
    for (let i = 0; i < 200 / host.dt; i++) {
      host.step();
      worst = Math.max(worst, Math.abs(host.state('q')!.position[0]));
    }
    const s = host.state('q')!;
    expect(s.mode).toBe('hold');
    expect(Math.hypot(s.position[0], s.position[1] - 1000)).toBeLessThan(3);
    expect(worst).toBeLessThan(30);
  });

  it('a wing-borne VTOL crabs: it heads along its air track, into the crosswind', () => {
    const host = new AgentHost({ wind: { steady: [10, 0, 0] } });
    host.spawn({ id: 'v', type: 'vtol', position: [0, 0, 300], velocity: [0, 50, 0], yaw: Math.PI / 2 });
    host.command('v', { kind: 'waypoints', waypoints: [[0, 20_000, 300]], speed: 50 });
    for (let i = 0; i < 90 / host.dt; i++) host.step();
    const s = host.state('v')!;
    expect(Math.abs(s.velocity[0])).toBeLessThan(1); // tracks north over the ground
    const expected = Math.atan2(s.velocity[1], s.velocity[0] - 10); // heading of the air velocity
    expect(s.attitude[2]).toBeCloseTo(expected, 2);
    expect(s.attitude[2] - Math.PI / 2).toBeGreaterThan(0.15); // about 11 degrees into the wind
  });

  it('is deterministic: two hosts with the same wind give bit-identical states', () => {
    const run = () => {
      const host = new AgentHost({ wind: { steady: [4, 3, 0], shear: 0.2, gusts: { amplitude: 2, seed: 9 } } });
      host.spawn({ id: 'a', type: 'quadrotor', position: [0, 0, 40] });
      host.spawn({ id: 'b', type: 'vtol', position: [100, 0, 200], velocity: [40, 0, 0] });
      host.command('a', { kind: 'waypoints', waypoints: [[500, 500, 80]] });
      host.command('b', { kind: 'velocity', velocity: [45, 10, 0] });
      for (let i = 0; i < 1500; i++) host.step();
      return host.states();
    };
    expect(run()).toEqual(run());
  });
});
