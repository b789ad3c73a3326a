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
