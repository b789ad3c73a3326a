import { createHash } from 'node:crypto';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import type { AgentState, ConvoyComms, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { Rng } from '../src/rng';

// The same seed and inputs give a bit-identical trajectory; a golden hash pins it, so any change to
// the dynamics, controllers or convoy model shows up here (regenerate deliberately with
// UPDATE_GOLDEN=1 npx vitest run packages/sim/test/determinism.test.ts).

const GOLDEN = join(import.meta.dirname, 'golden', 'trajectory.json');

function scenario(seed: number, comms?: ConvoyComms): { samples: number; hash: string; last: AgentState[] } {
  const rng = new Rng(seed);
  const host = new AgentHost({ seed });
  host.spawn({ id: 'quad', type: 'quadrotor', position: [0, 0, 0] });
  host.command('quad', { kind: 'takeoff', altitude: 25 });
  host.spawn({ id: 'scout', type: 'quadrotor', position: [rng.range(-50, 50), rng.range(-50, 50), 40] });
  host.command('scout', { kind: 'waypoints', waypoints: [[200, 0, 40], [200, 200, 60], [0, 200, 40]], loop: true });
  const ids: string[] = [];
  for (let i = 0; i < 5; i++) {
    const id = `taxi-${i}`;
    ids.push(id);
    host.spawn({ id, type: 'vtol', position: [i * 90 + rng.range(-15, 15), rng.range(-40, 40), 150], velocity: [rng.range(0, 8), rng.range(-3, 3), 0] });
  }
  const route: Vec3[] = [[0, 0, 150], [3000, 0, 150], [3000, 2000, 180]];
  host.setConvoy({ id: 'c', leaderId: ids[0], members: [...ids, 'remote'], nominalRoute: route, route, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS }, speed: 35, status: 'enroute', ...(comms ? { comms } : {}) });
  for (const id of ids) host.command(id, { kind: 'convoy', convoyId: 'c' });

  const values: number[] = [];
  const ticks = Math.round(60 / host.dt);
  let remote: AgentState = { id: 'remote', seq: 0, t: 0, position: [-200, 80, 150], velocity: [30, 0, 0], attitude: [0, 0, 0], mode: 'convoy' };
  for (let t = 1; t <= ticks; t++) {
    if (t % 5 === 0) {
      remote = { ...remote, seq: remote.seq + 1, position: [remote.position[0] + 30 * 0.1, 80, 150] };
      host.observe([remote]);
    }
    if (t === 1500) host.command('quad', { kind: 'velocity', velocity: [4, -2, 1] });
    host.step();
    host.takeDue();
    if (t % 10 === 0) {
      for (const s of host.states()) values.push(s.t, s.seq, ...s.position, ...s.velocity, ...s.attitude);
    }
  }
  const bytes = Buffer.from(new Float64Array(values).buffer);
  return { samples: values.length / 11, hash: createHash('sha256').update(bytes).digest('hex'), last: host.states() };
}

describe('determinism', () => {
  it('gives a bit-identical trajectory for the same seed and inputs', () => {
    const a = scenario(2024);
    const b = scenario(2024);
    expect(a.samples).toBeGreaterThan(300);
    expect(b.hash).toBe(a.hash);
    expect(b.last).toEqual(a.last);
    expect(scenario(2025).hash).not.toBe(a.hash);
  });

  it('matches the golden trajectory', () => {
    const run = scenario(2024);
    if (process.env.UPDATE_GOLDEN === '1' || !existsSync(GOLDEN)) {
      writeFileSync(GOLDEN, `${JSON.stringify({ seed: 2024, samples: run.samples, sha256: run.hash, last: run.last }, null, 2)}\n`);
    }
    const golden = JSON.parse(readFileSync(GOLDEN, 'utf8')) as { samples: number; sha256: string; last: AgentState[] };
    expect(run.samples).toBe(golden.samples);
    // On mismatch, compare the last states first: they show which agent drifted.
    expect(run.last).toEqual(golden.last);
    expect(run.hash).toBe(golden.sha256);
  });

  it('a zero communication model gives the golden trajectory', () => {
    const golden = JSON.parse(readFileSync(GOLDEN, 'utf8')) as { sha256: string };
    expect(scenario(2024, {}).hash).toBe(golden.sha256);
    expect(scenario(2024, { delay: 0, jitter: 0, loss: { kind: 'gilbert-elliott', p: 0, r: 0.5 }, noise: { position: 0, velocity: 0 }, seed: 3 }).hash).toBe(golden.sha256);
    expect(scenario(2024, { delay: 0.2 }).hash).not.toBe(golden.sha256);
  });
});
