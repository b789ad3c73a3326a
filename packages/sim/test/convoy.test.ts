import type { AgentState, ConvoyPlan, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { DEFAULT_CONVOY_PARAMS, cohesionRadius } from '../src/convoy';
import { distanceToRoute } from '../src/route';
import { Rng } from '../src/rng';
import { VTOL, horizontalAccelLimit } from '../src/vehicles';

// Convoys of VTOL air taxis from seeded, scattered starts, measured every tick.

interface Metrics {
  spread: number; // RMS deviation of velocities from their mean, m/s
  diameter: number; // largest pairwise distance, m
  minDistance: number; // smallest pairwise distance, m
  meanSpeed: number;
}

function measure(states: AgentState[]): Metrics {
  const n = states.length;
  const mean = [0, 1, 2].map((k) => states.reduce((a, s) => a + s.velocity[k], 0) / n);
  let sq = 0;
  for (const s of states) sq += (s.velocity[0] - mean[0]) ** 2 + (s.velocity[1] - mean[1]) ** 2 + (s.velocity[2] - mean[2]) ** 2;
  let diameter = 0;
  let minDistance = Infinity;
  for (let i = 0; i < n; i++) {
    for (let j = i + 1; j < n; j++) {
      const a = states[i].position;
      const b = states[j].position;
      const d = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
      diameter = Math.max(diameter, d);
      minDistance = Math.min(minDistance, d);
    }
  }
  return { spread: Math.sqrt(sq / n), diameter, minDistance, meanSpeed: Math.hypot(mean[0], mean[1], mean[2]) };
}

const ROUTE: Vec3[] = [[0, 0, 150], [6000, 0, 150], [6000, 5000, 200], [12000, 5000, 200]];
const SPEED = 40;

function scatteredConvoy(n: number, seed: number): { host: AgentHost; ids: string[]; plan: ConvoyPlan } {
  const rng = new Rng(seed);
  const host = new AgentHost({ seed });
  const ids: string[] = [];
  const side = Math.ceil(Math.sqrt(n));
  for (let i = 0; i < n; i++) {
    const id = `taxi-${i}`;
    ids.push(id);
    host.spawn({
      id,
      type: 'vtol',
      position: [(i % side) * 90 + rng.range(-20, 20) - 200, Math.floor(i / side) * 90 + rng.range(-20, 20) - 100, 150 + rng.range(-20, 20)],
      velocity: [rng.range(-4, 4) + 5, rng.range(-4, 4), rng.range(-1, 1)],
      yaw: rng.range(-Math.PI, Math.PI),
    });
  }
  const plan: ConvoyPlan = {
    id: 'convoy-1',
    leaderId: ids[0],
    members: ids,
    nominalRoute: ROUTE,
    route: ROUTE,
    revision: 0,
    params: { ...DEFAULT_CONVOY_PARAMS },
    speed: SPEED,
    status: 'enroute',
  };
  host.setConvoy(plan);
  for (const id of ids) host.command(id, { kind: 'convoy', convoyId: plan.id });
  return { host, ids, plan };
}

describe('N-convoy of VTOL air taxis', () => {
  for (const n of [2, 6, 20]) {
    it(`${n} taxis: align, stay bounded and separated, follow the leader's route`, () => {
      const { host, plan } = scatteredConvoy(n, 1000 + n);
      const start = measure(host.states());
      const params = plan.params;
      const cohesion = cohesionRadius(params, n);
      let minDistance = Infinity;
      let maxDiameter = 0;
      let maxLeaderOffRoute = 0;
      let maxSpeed = 0;
      let maxAccel = 0;
      let maxVerticalAccel = 0;
      let prev = host.states();
      let straight: Metrics | undefined;
      const ticks = Math.round(600 / host.dt);
      for (let t = 1; t <= ticks; t++) {
        host.step();
        const states = host.states();
        const m = measure(states);
        minDistance = Math.min(minDistance, m.minDistance);
        maxDiameter = Math.max(maxDiameter, m.diameter);
        states.forEach((s, k) => {
          maxSpeed = Math.max(maxSpeed, Math.hypot(s.velocity[0], s.velocity[1]));
          const p = prev[k].velocity;
          maxAccel = Math.max(maxAccel, Math.hypot(s.velocity[0] - p[0], s.velocity[1] - p[1]) / host.dt);
          maxVerticalAccel = Math.max(maxVerticalAccel, Math.abs(s.velocity[2] - p[2]) / host.dt);
        });
        prev = states;
        if (host.time >= 30) maxLeaderOffRoute = Math.max(maxLeaderOffRoute, distanceToRoute(plan.route, states[0].position));
        if (t === Math.round(140 / host.dt)) straight = m; // end of the first straight leg
      }
      const end = measure(host.states());
      const leader = host.state(plan.leaderId)!;

      if (n > 2) expect(start.spread).toBeGreaterThan(1.5);
      // Velocities align: the spread shrinks by an order of magnitude on the straight leg and at the end.
      expect(straight!.spread).toBeLessThan(Math.max(0.3, start.spread / 10));
      expect(end.spread).toBeLessThan(0.2);
      expect(Math.abs(straight!.meanSpeed - SPEED)).toBeLessThan(2.5);
      // Bounded: never wider than its start or the cohesion disc plus a spacing, whichever is larger.
      expect(maxDiameter).toBeLessThanOrEqual(Math.max(start.diameter, 2 * cohesion) + params.spacing);
      expect(end.diameter).toBeLessThan(2 * cohesion + params.spacing);
      // Separated at every tick.
      expect(minDistance).toBeGreaterThanOrEqual(params.minSeparation);
      // Vehicle limits hold inside the convoy (every tick, every member).
      expect(maxSpeed).toBeLessThanOrEqual(VTOL.maxSpeed);
      expect(maxAccel).toBeLessThanOrEqual(horizontalAccelLimit(VTOL, VTOL.maxSpeed) + 1e-9);
      expect(maxVerticalAccel).toBeLessThanOrEqual(VTOL.maxVerticalAccel + 0.6); // climb limit eases in transition
      // The leader follows the route (corner cutting bounded by the lookahead) to its end; the convoy with it.
      expect(maxLeaderOffRoute).toBeLessThan(130);
      const last = ROUTE[ROUTE.length - 1];
      expect(Math.hypot(leader.position[0] - last[0], leader.position[1] - last[1], leader.position[2] - last[2])).toBeLessThan(15);
      for (const s of host.states()) {
        expect(Math.hypot(s.position[0] - last[0], s.position[1] - last[1])).toBeLessThan(2 * cohesion + params.spacing);
      }
    });
  }

  it('works across owners: a follower in another host, fed the leader state at 10 Hz, keeps up', () => {
    const a = new AgentHost();
    const b = new AgentHost();
    a.spawn({ id: 'lead', type: 'vtol', position: [0, 0, 150] });
    b.spawn({ id: 'follow', type: 'vtol', position: [-120, 60, 140] });
    const plan: ConvoyPlan = {
      id: 'c2',
      leaderId: 'lead',
      members: ['lead', 'follow'],
      nominalRoute: ROUTE,
      route: ROUTE,
      revision: 0,
      params: { ...DEFAULT_CONVOY_PARAMS },
      speed: SPEED,
      status: 'enroute',
    };
    a.setConvoy(plan);
    b.setConvoy(plan);
    a.command('lead', { kind: 'convoy', convoyId: 'c2' });
    b.command('follow', { kind: 'convoy', convoyId: 'c2' });
    let worst = 0;
    let closest = Infinity;
    for (let t = 0; t < Math.round(200 / a.dt); t++) {
      a.step();
      b.step();
      // Each side publishes at its rate; the other observes what arrives.
      b.observe(a.takeDue());
      a.observe(b.takeDue());
      const d = Math.hypot(...([0, 1, 2].map((k) => a.state('lead')!.position[k] - b.state('follow')!.position[k]) as [number, number, number]));
      closest = Math.min(closest, d);
      if (a.time > 60) worst = Math.max(worst, d);
    }
    const vl = a.state('lead')!.velocity;
    const vf = b.state('follow')!.velocity;
    expect(Math.hypot(vl[0] - vf[0], vl[1] - vf[1], vl[2] - vf[2])).toBeLessThan(1);
    expect(worst).toBeLessThan(2 * DEFAULT_CONVOY_PARAMS.spacing);
    expect(closest).toBeGreaterThanOrEqual(DEFAULT_CONVOY_PARAMS.minSeparation);
    expect(a.state('lead')!.position[0]).toBeGreaterThan(5000);
  });

  it('reroutes: a new revision of the plan sends the leader along the new route', () => {
    const { host, plan } = scatteredConvoy(4, 77);
    for (let t = 0; t < Math.round(60 / host.dt); t++) host.step();
    const detour: Vec3[] = [host.state(plan.leaderId)!.position, [3000, -3000, 150], [6000, -3000, 150]];
    host.setConvoy({ ...plan, route: detour, revision: 1, status: 'rerouted' });
    for (let t = 0; t < Math.round(200 / host.dt); t++) host.step();
    const leader = host.state(plan.leaderId)!;
    expect(distanceToRoute(detour, leader.position)).toBeLessThan(120);
    expect(leader.position[1]).toBeLessThan(-2000);
  });
  it('waits in hold while the plan is unknown, and holds where it is when the convoy is disbanded', () => {
    const host = new AgentHost();
    host.spawn({ id: 'a', type: 'vtol', position: [0, 0, 150] });
    host.command('a', { kind: 'convoy', convoyId: 'later' });
    for (let t = 0; t < 200; t++) host.step();
    expect(host.state('a')!.mode).toBe('convoy');
    expect(host.state('a')!.position).toEqual([0, 0, 150]);
    const plan: ConvoyPlan = {
      id: 'later',
      leaderId: 'a',
      members: ['a'],
      nominalRoute: ROUTE,
      route: ROUTE,
      revision: 0,
      params: { ...DEFAULT_CONVOY_PARAMS },
      speed: SPEED,
      status: 'enroute',
    };
    host.setConvoy(plan);
    for (let t = 0; t < Math.round(30 / host.dt); t++) host.step();
    const moving = host.state('a')!;
    expect(moving.position[0]).toBeGreaterThan(300);
    host.setConvoy({ ...plan, status: 'disbanded' });
    expect(host.state('a')!.mode).toBe('hold');
    expect(host.snapshot('a')!.command).toEqual({ kind: 'hold', position: moving.position });
  });
  it('hands the leader over mid-route: the new owner picks the route up where it was, without a jump', () => {
    const a = new AgentHost();
    a.spawn({ id: 'lead', type: 'vtol', position: [0, 0, 150] });
    const plan: ConvoyPlan = {
      id: 'c3',
      leaderId: 'lead',
      members: ['lead'],
      nominalRoute: ROUTE,
      route: ROUTE,
      revision: 0,
      params: { ...DEFAULT_CONVOY_PARAMS },
      speed: SPEED,
      status: 'enroute',
    };
    a.setConvoy(plan);
    a.command('lead', { kind: 'convoy', convoyId: 'c3' });
    for (let t = 0; t < Math.round(200 / a.dt); t++) a.step(); // past the first corner
    const snap = a.snapshot('lead')!;
    expect(snap.state.position[1]).toBeGreaterThan(500);
    const b = new AgentHost();
    b.setConvoy(plan);
    b.adopt({ announcement: { id: 'lead', type: 'vtol', ownerId: 'w', ownerKind: 'worker', name: 'lead', state: snap.state }, state: snap.state, command: snap.command });
    for (let t = 0; t < Math.round(100 / a.dt); t++) {
      a.step();
      b.step();
    }
    // Same route progress, same flight: the adopter computes exactly what the first owner does.
    expect(b.state('lead')!.position).toEqual(a.state('lead')!.position);
    expect(distanceToRoute(ROUTE, b.state('lead')!.position)).toBeLessThan(130);
  });
});
