import { describe, expect, it } from 'vitest';
import { ConvoyRole, DEFAULT_CONVOY_GAINS, DEFAULT_CONVOY_PARAMS, SUM_STRIDE, addPair, cohesionRadius, finishAcceleration } from '../src/convoy';
import { ConvoySwarm } from '../src/convoySwarm';
import { PHI_TABLE_ERROR } from '../src/phi';
import { Rng } from '../src/rng';

// ConvoySwarm (cell list, struct-of-arrays sweep, tabulated phi) against the model evaluated the
// plain way: exact phi through addPair over every pair, then finishAcceleration.

describe('ConvoySwarm against the exact model', () => {
  it('one step gives the velocities of the exact pair terms to within the phi table error', () => {
    const n = 600;
    const params = { ...DEFAULT_CONVOY_PARAMS };
    const swarm = new ConvoySwarm({ n, params, route: [[0, 0, 150], [20_000, 0, 150]], speed: 40, maxAccel: 1e9, maxSpeed: 1e9 });
    const rng = new Rng(77);
    for (let i = 0; i < n; i++) {
      swarm.pos[3 * i] = rng.range(-1500, 1500);
      swarm.pos[3 * i + 1] = rng.range(-1500, 1500);
      swarm.pos[3 * i + 2] = rng.range(100, 200);
      for (let d = 0; d < 3; d++) swarm.vel[3 * i + d] = rng.range(-10, 10);
    }
    const pos = Float64Array.from(swarm.pos);
    const vel = Float64Array.from(swarm.vel);
    const sums = new Float64Array(SUM_STRIDE * n);
    for (let i = 0; i < n; i++) for (let j = i + 1; j < n; j++) addPair(i, j, pos, vel, params, DEFAULT_CONVOY_GAINS, sums, true);
    const ref = new Float64Array([pos[0], pos[1], pos[2], vel[0], vel[1], vel[2]]);
    const acc = new Float64Array(3 * n);
    const cohesion = cohesionRadius(params, n);
    for (let i = 1; i < n; i++) finishAcceleration(i, pos, vel, sums, params, DEFAULT_CONVOY_GAINS, ConvoyRole.Follower, ref, cohesion, acc, 3 * i);
    const dt = 0.02;
    swarm.step(dt);
    let worst = 0;
    let largest = 0;
    for (let i = 1; i < n; i++) {
      for (let d = 0; d < 3; d++) {
        const exact = vel[3 * i + d] + acc[3 * i + d] * dt;
        worst = Math.max(worst, Math.abs(swarm.vel[3 * i + d] - exact));
        largest = Math.max(largest, Math.abs(acc[3 * i + d]));
      }
    }
    expect(largest).toBeGreaterThan(1); // the pair terms did act
    // Consensus errs by at most beta * PHI_TABLE_ERROR * |dv| per neighbour (|dv| <= 35 m/s here),
    // averaged over the neighbours; the spacing spring by kSpacing * PHI_TABLE_ERROR * sigma.
    const bound = dt * (params.beta * PHI_TABLE_ERROR * 35 + DEFAULT_CONVOY_GAINS.kSpacing * PHI_TABLE_ERROR * params.sigma) + 1e-12;
    expect(worst).toBeLessThan(bound);
  });
});

describe('ConvoySwarm neighbour list against the all-pairs step', () => {
  // Two overlapping groups flying through each other (24 m/s apart), so pairs enter and leave sigma
  // all the time: the list is reused and rebuilt, and every step must match the O(n^2) sweep.
  function crossing(skin?: number): ConvoySwarm {
    const n = 240;
    const s = new ConvoySwarm({ n, params: { ...DEFAULT_CONVOY_PARAMS }, route: [[0, 0, 150], [20_000, 0, 150]], speed: 40, maxAccel: 3, maxSpeed: 60, skin });
    const rng = new Rng(91);
    for (let i = 0; i < n; i++) {
      const east = i % 2 === 0;
      s.pos[3 * i] = (east ? -300 : 300) + rng.range(-400, 400);
      s.pos[3 * i + 1] = rng.range(-500, 500);
      s.pos[3 * i + 2] = 150 + rng.range(-20, 20);
      s.vel[3 * i] = east ? 12 : -12;
      s.vel[3 * i + 1] = rng.range(-2, 2);
    }
    return s;
  }

  function worstAfterSteps(a: ConvoySwarm, b: ConvoySwarm, steps: number, each?: (t: number) => void): number {
    let worst = 0;
    for (let t = 0; t < steps; t++) {
      each?.(t);
      a.step(0.02, false);
      b.step(0.02, true);
      for (let k = 0; k < a.pos.length; k++) worst = Math.max(worst, Math.abs(a.pos[k] - b.pos[k]), Math.abs(a.vel[k] - b.vel[k]), Math.abs(a.acceleration[k] - b.acceleration[k]));
    }
    return worst;
  }

  it('agrees with the all-pairs sweep every step while the list is reused and rebuilt', () => {
    const a = crossing();
    const b = crossing();
    const gap = (s: ConvoySwarm): number => {
      let d = 0;
      for (let i = 0; i < s.n; i++) d += (i % 2 === 0 ? -1 : 1) * s.pos[3 * i];
      return d / (s.n / 2);
    };
    const before = gap(a);
    const worst = worstAfterSteps(a, b, 300);
    // Same pairs, same terms: only the order of summation differs (rounding).
    expect(worst).toBeLessThan(1e-9);
    expect(a.listBuilds).toBeGreaterThan(3);
    expect(a.listBuilds).toBeLessThan(100); // reused most steps
    // the groups did move through each other (their mean east positions came over 50 m closer)
    expect(before - gap(a)).toBeGreaterThan(50);
  });

  it('a skin of 0 rebuilds every step and agrees too', () => {
    const a = crossing(0);
    const b = crossing(0);
    expect(worstAfterSteps(a, b, 40)).toBeLessThan(1e-9);
    expect(a.listBuilds).toBe(40);
  });

  it('catches agents moved between steps (the list is checked against the positions it is given)', () => {
    const a = crossing();
    const b = crossing();
    const worst = worstAfterSteps(a, b, 60, (t) => {
      if (t % 20 !== 10) return;
      // move agent 7 into the middle of the other group, in both
      for (const s of [a, b]) {
        s.pos[3 * 7] = s.pos[3 * 8];
        s.pos[3 * 7 + 1] = s.pos[3 * 8 + 1] + 40;
      }
    });
    expect(worst).toBeLessThan(1e-9);
  });

  it('names a bad skin', () => {
    const base = { n: 3, params: { ...DEFAULT_CONVOY_PARAMS }, route: [[0, 0, 150], [1, 0, 150]] as [number, number, number][], speed: 4, maxAccel: 3, maxSpeed: 6 };
    expect(() => new ConvoySwarm({ ...base, skin: -1 })).toThrow(/skin must be between 0 and sigma \(250\) m, got -1/);
    expect(() => new ConvoySwarm({ ...base, skin: Number.NaN })).toThrow(/skin must be between/);
  });
});
