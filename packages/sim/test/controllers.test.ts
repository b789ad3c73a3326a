import type { Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { QUADROTOR, VTOL, lateralAccelLimit, maxClimb, minTurnRadius } from '../src/vehicles';
import { dist, flyChecked } from './helpers';

const DEG = Math.PI / 180;

function expectWithinLimits(report: ReturnType<typeof flyChecked>['report'], verticalSlack = 1e-9): void {
  expect(report.speedExcess).toBeLessThanOrEqual(1e-9);
  expect(report.climbExcess).toBeLessThanOrEqual(1e-9);
  expect(report.accelExcess).toBeLessThanOrEqual(1e-6);
  expect(report.verticalAccelExcess).toBeLessThanOrEqual(verticalSlack);
}

describe('waypoint control', () => {
  it('quadrotor: visits every waypoint within tolerance, in time, within its limits every tick', () => {
    const host = new AgentHost();
    host.spawn({ id: 'q1', type: 'quadrotor', position: [0, 0, 30] });
    const wps: Vec3[] = [[150, 0, 30], [150, 150, 50], [0, 150, 40], [0, 0, 30]];
    host.command('q1', { kind: 'waypoints', waypoints: wps, tolerance: 1.5, speed: 10 });
    expect(host.state('q1')!.mode).toBe('waypoint');
    const closest = wps.map(() => Infinity);
    const { seconds, done, report } = flyChecked(host, 'q1', QUADROTOR, 120, (s) => s.mode === 'hold', (s) => {
      wps.forEach((w, i) => (closest[i] = Math.min(closest[i], dist(s.position, w))));
    });
    expect(done).toBe(true);
    // ~603 m of path at 10 m/s plus slowing for three corners.
    expect(seconds).toBeGreaterThan(60);
    expect(seconds).toBeLessThan(100);
    for (const c of closest) expect(c).toBeLessThanOrEqual(1.5);
    expectWithinLimits(report);
    expect(dist(host.state('q1')!.position, wps[3])).toBeLessThanOrEqual(1.5);
    expect(host.snapshot('q1')!.command).toEqual({ kind: 'hold', position: wps[3] });
  });

  it('VTOL: flies a 6.8 km circuit within tolerance, in time and within limits', () => {
    const host = new AgentHost();
    host.spawn({ id: 'v1', type: 'vtol', position: [0, 0, 150] });
    const wps: Vec3[] = [[2000, 0, 300], [2000, 2000, 300], [0, 0, 150]];
    host.command('v1', { kind: 'waypoints', waypoints: wps, speed: 50 });
    const closest = wps.map(() => Infinity);
    let top = 0;
    const { seconds, done, report } = flyChecked(host, 'v1', VTOL, 400, (s) => s.mode === 'hold', (s) => {
      wps.forEach((w, i) => (closest[i] = Math.min(closest[i], dist(s.position, w))));
      top = Math.max(top, Math.hypot(s.velocity[0], s.velocity[1]));
    });
    expect(done).toBe(true);
    expect(seconds).toBeGreaterThan(6828 / 50);
    expect(seconds).toBeLessThan(320);
    for (const c of closest) expect(c).toBeLessThanOrEqual(VTOL.arrivalTolerance);
    expect(top).toBeGreaterThan(45); // reached cruise on the long legs
    expect(top).toBeLessThanOrEqual(50 + 0.1);
    expectWithinLimits(report, 0.6); // climb limit eases in transition (see helpers)
  });

  it('loops when asked and keeps going', () => {
    const host = new AgentHost();
    host.spawn({ id: 'q', type: 'quadrotor', position: [0, 0, 20] });
    host.command('q', { kind: 'waypoints', waypoints: [[40, 0, 20], [40, 40, 20], [0, 40, 20]], loop: true });
    let laps = 0;
    let near = false;
    flyChecked(host, 'q', QUADROTOR, 90, () => false, (s) => {
      const d = dist(s.position, [40, 0, 20]);
      if (d < 1.5 && !near) laps++;
      near = d < 1.5;
    });
    expect(laps).toBeGreaterThanOrEqual(3);
    expect(host.state('q')!.mode).toBe('waypoint');
  });
});

describe('hold (station keeping)', () => {
  it('stays exactly in place when undisturbed', () => {
    const host = new AgentHost();
    host.spawn({ id: 'q', type: 'quadrotor', position: [10, 20, 40] });
    host.advance(1);
    for (let i = 0; i < 30; i++) host.advance(1);
    expect(dist(host.state('q')!.position, [10, 20, 40])).toBeLessThan(1e-9);
  });

  it('returns to and keeps its position after a push', () => {
    for (const [type, p, bound] of [['quadrotor', QUADROTOR, 10], ['vtol', VTOL, 60]] as const) {
      const host = new AgentHost();
      const home: Vec3 = [0, 0, 100];
      host.spawn({ id: 'a', type, position: home, velocity: [5, -3, 1] });
      expect(host.state('a')!.mode).toBe('hold');
      let excursion = 0;
      const { report } = flyChecked(host, 'a', p, 40, () => false, (s) => (excursion = Math.max(excursion, dist(s.position, home))));
      expect(excursion).toBeGreaterThan(1);
      expect(excursion).toBeLessThan(bound);
      expectWithinLimits(report);
      let late = 0;
      flyChecked(host, 'a', p, 60, () => false, (s) => (late = Math.max(late, dist(s.position, home))));
      expect(late).toBeLessThan(0.1);
    }
  });
});

describe('take-off and landing', () => {
  for (const [type, p] of [['quadrotor', QUADROTOR], ['vtol', VTOL]] as const) {
    it(`${type}: takes off to the altitude and holds, then lands and is landed`, () => {
      const host = new AgentHost();
      host.spawn({ id: 'a', type, position: [5, 5, 0] });
      expect(host.state('a')!.mode).toBe('landed');
      host.advance(0.5);
      expect(host.state('a')!.position).toEqual([5, 5, 0]);
      host.command('a', { kind: 'takeoff', altitude: 40 });
      expect(host.state('a')!.mode).toBe('takeoff');
      const up = flyChecked(host, 'a', p, 60, (s) => s.mode === 'hold');
      expect(up.done).toBe(true);
      expect(up.seconds).toBeGreaterThan(40 / maxClimb(p, 0));
      expect(up.seconds).toBeLessThan(40);
      const s = host.state('a')!;
      expect(Math.abs(s.position[2] - 40)).toBeLessThan(0.3);
      expect(Math.hypot(s.position[0] - 5, s.position[1] - 5)).toBeLessThan(1e-9);
      expectWithinLimits(up.report);
      host.command('a', { kind: 'land' });
      let touchdown = 0;
      let prevVz = 0;
      const down = flyChecked(host, 'a', p, 120, (st) => st.mode === 'landed', (st) => {
        if (st.mode === 'landed') touchdown = -prevVz;
        prevVz = st.velocity[2];
      });
      expect(down.done).toBe(true);
      const l = host.state('a')!;
      expect(l.position[2]).toBe(0);
      expect(l.velocity).toEqual([0, 0, 0]);
      expect(touchdown).toBeLessThanOrEqual(p.landingSpeed + 0.05);
      expect(host.snapshot('a')!.command).toBeUndefined();
    });
  }
});

describe('velocity and attitude control', () => {
  it('tracks a commanded velocity', () => {
    const host = new AgentHost();
    host.spawn({ id: 'q', type: 'quadrotor', position: [0, 0, 50] });
    host.command('q', { kind: 'velocity', velocity: [8, -4, 1] });
    const { report } = flyChecked(host, 'q', QUADROTOR, 15);
    const v = host.state('q')!.velocity;
    expect(dist(v, [8, -4, 1])).toBeLessThan(0.01);
    expectWithinLimits(report);
    // Heading follows the velocity.
    expect(host.state('q')!.attitude[2]).toBeCloseTo(Math.atan2(-4, 8), 3);
  });

  it('flies a commanded attitude: bank right at yaw 0 moves south, climb rate held', () => {
    const host = new AgentHost();
    host.spawn({ id: 'q', type: 'quadrotor', position: [0, 0, 50] });
    host.command('q', { kind: 'attitude', attitude: [10 * DEG, 0, 0], climbRate: 2 });
    for (let i = 0; i < 4; i++) host.advance(1);
    const s = host.state('q')!;
    expect(s.mode).toBe('attitude');
    expect(s.attitude[0]).toBeCloseTo(10 * DEG, 4);
    expect(s.attitude[1]).toBeCloseTo(0, 6);
    expect(s.velocity[1]).toBeLessThan(-5); // right of east is south
    expect(Math.abs(s.velocity[0])).toBeLessThan(1e-6);
    expect(s.velocity[2]).toBeCloseTo(2, 1);
  });
});

describe('VTOL versus quadrotor', () => {
  it('documents limits that differ between hover and cruise', () => {
    expect(VTOL.maxSpeed).toBeGreaterThan(3 * QUADROTOR.maxSpeed);
    expect(lateralAccelLimit(VTOL, 60)).toBeGreaterThan(2 * lateralAccelLimit(VTOL, 5));
    expect(maxClimb(VTOL, 60)).toBeGreaterThan(maxClimb(VTOL, 5));
    expect(minTurnRadius(VTOL, 60)).toBeGreaterThan(10 * minTurnRadius(QUADROTOR, QUADROTOR.maxSpeed));
  });

  it('in flight: the VTOL cruises faster than a quadrotor can fly, and turns wider, banking into the turn', () => {
    const result: Record<string, { top: number; overshoot: number; bank: number }> = {};
    for (const [type, p] of [['quadrotor', QUADROTOR], ['vtol', VTOL]] as const) {
      const host = new AgentHost();
      host.spawn({ id: 'a', type, position: [0, 0, 200] });
      host.command('a', { kind: 'velocity', velocity: [70, 0, 0] });
      const run = flyChecked(host, 'a', p, 60);
      expectWithinLimits(run.report);
      const s0 = host.state('a')!;
      const top = Math.hypot(s0.velocity[0], s0.velocity[1]);
      // Turn left to north at the same speed; how far does it carry on east, how hard does it bank?
      host.command('a', { kind: 'velocity', velocity: [0, top, 0] });
      let bank = 0;
      const turn = flyChecked(host, 'a', p, 120, (s) => s.velocity[0] < 0.1 * top, (s) => (bank = Math.min(bank, s.attitude[0])));
      expect(turn.done).toBe(true);
      expectWithinLimits(turn.report);
      result[type] = { top, overshoot: host.state('a')!.position[0] - s0.position[0], bank };
    }
    expect(result.quadrotor.top).toBeLessThanOrEqual(QUADROTOR.maxSpeed + 1e-9);
    expect(result.vtol.top).toBeGreaterThan(65);
    expect(result.vtol.top).toBeGreaterThan(result.quadrotor.top * 4);
    expect(result.vtol.overshoot).toBeGreaterThan(10 * result.quadrotor.overshoot);
    // A left (counter-clockwise) turn banks left: roll < 0 with roll > 0 = right side down.
    expect(result.vtol.bank).toBeLessThan(-20 * DEG);
    expect(result.quadrotor.bank).toBeLessThan(-10 * DEG);
  });
});
