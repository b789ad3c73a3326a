import type { ConvoyComms, ConvoyParams, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { type ConvoyGains, DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { convoyRhs } from '../src/convoyRhs';
import { ConvoySwarm, MAX_COMMS_AGENTS } from '../src/convoySwarm';
import { Rng } from '../src/rng';

// ConvoySwarm through the communication model: per-receiver views checked against convoyRhs on
// delayed states, the same link traces as an AgentHost flying the same plan, and the zero model
// leaving the shared-pair path untouched.

const NO_L: ConvoyGains = { kLeader: 0, kFollow: 0, kSpacing: 0, kAltitude: 0, kCohesion: 0, kRepulsion: 0, repulsionRange: 0, kClosing: 0 };
const DT = 0.02;
const ROUTE: Vec3[] = [[0, 0, 150], [1e5, 0, 150]];
const SUM: ConvoyParams = { ...DEFAULT_CONVOY_PARAMS, coupling: 'sum' };

/** Six agents scattered within 200 m, l_i off, coupling sum, exact phi, no vehicle limits. */
function swarm(comms: ConvoyComms | undefined, extra: { convoyId?: string; gains?: Partial<ConvoyGains>; n?: number } = {}): ConvoySwarm {
  const n = extra.n ?? 6;
  const s = new ConvoySwarm({ n, params: SUM, gains: extra.gains ?? NO_L, route: ROUTE, speed: 40, maxAccel: 1e9, maxSpeed: 1e9, exactPhi: true, comms, convoyId: extra.convoyId });
  const rng = new Rng(41);
  for (let i = 0; i < n; i++) {
    s.pos[3 * i] = rng.range(0, 200);
    s.pos[3 * i + 1] = rng.range(0, 200);
    s.pos[3 * i + 2] = 150;
    s.vel[3 * i] = rng.range(5, 20);
    s.vel[3 * i + 1] = rng.range(-5, 5);
  }
  return s;
}

const vec = (a: Float64Array, i: number): Vec3 => [a[3 * i], a[3 * i + 1], a[3 * i + 2]];

describe('ConvoySwarm through the links', () => {
  it("with a 0.2 s delay each acceleration is convoyRhs on the neighbours' states 0.2 s old", () => {
    const s = swarm({ delay: 0.2 });
    const n = s.n;
    const lag = 10;
    const history: { pos: Float64Array; vel: Float64Array }[] = [];
    let checked = 0;
    let largest = 0;
    for (let t = 0; t < 80; t++) {
      const now = { pos: Float64Array.from(s.pos), vel: Float64Array.from(s.vel) };
      history.push(now);
      s.step(DT);
      if (t < lag) continue;
      const old = history[t - lag];
      for (let i = 1; i < n; i++) {
        const positions = Array.from({ length: n }, (_, j) => vec(j === i ? now.pos : old.pos, j));
        const velocities = Array.from({ length: n }, (_, j) => vec(j === i ? now.vel : old.vel, j));
        const zeta = Array.from({ length: n }, (_, r) => Array.from({ length: n }, (_, c) => (r === i && c !== i ? 1 : 0)));
        const ref = convoyRhs({ positions, velocities, beta: 1, sigma: 250, zeta })[i];
        const a = vec(s.acceleration, i);
        expect(Math.hypot(a[0] - ref[0], a[1] - ref[1], a[2] - ref[2])).toBeLessThanOrEqual(1e-9 * Math.max(Math.hypot(...ref), 1e-3));
        largest = Math.max(largest, Math.hypot(...ref));
        checked++;
      }
    }
    expect(checked).toBe(70 * (n - 1));
    expect(largest).toBeGreaterThan(1); // the consensus term did act
    // and the current states would have given something else: the delay is really there
    const positions = Array.from({ length: n }, (_, j) => vec(history[79].pos, j));
    const velocities = Array.from({ length: n }, (_, j) => vec(history[79].vel, j));
    const undelayed = convoyRhs({ positions, velocities, beta: 1, sigma: 250, zeta: Array.from({ length: n }, (_, r) => Array.from({ length: n }, (_, c) => (r > 0 && c !== r ? 1 : 0))) });
    expect(Math.abs(undelayed[1][0] - s.acceleration[3])).toBeGreaterThan(1e-3);
    const stats = s.linkStats()!;
    expect(stats.meanAge).toBeCloseTo(0.2, 9);
    expect(stats.p95Age).toBeCloseTo(0.2, 9);
  });

  it('sees the same neighbour traces as an AgentHost flying the same plan (same link seeds)', () => {
    const comms: ConvoyComms = { delay: 0.1, jitter: 0.3, rate: 10, loss: { kind: 'gilbert-elliott', p: 0.1, r: 0.3 }, noise: { position: 2, velocity: 0.3 }, seed: 7 };
    const n = 6;
    const ids = Array.from({ length: n }, (_, i) => String(i));
    const host = new AgentHost({ dt: DT });
    const rng = new Rng(5);
    ids.forEach((id) => host.spawn({ id, type: 'vtol', position: [rng.range(0, 300), rng.range(0, 300), 150], velocity: [30, 0, 0] }));
    host.setConvoy({ id: 'c', leaderId: '0', members: ids, nominalRoute: ROUTE, route: ROUTE, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS }, speed: 40, status: 'enroute', comms });
    for (const id of ids) host.command(id, { kind: 'convoy', convoyId: 'c' });
    // different dynamics (full vehicle models, other starts, other gains): only the links are alike
    const s = swarm(comms, { convoyId: 'c', gains: {} });
    const other = swarm({ ...comms, seed: 8 }, { convoyId: 'c', gains: {} });
    let differs = 0;
    for (let t = 0; t < 500; t++) {
      host.step();
      s.step(DT);
      other.step(DT);
      const a = host.linkStats('c')!;
      const b = s.linkStats()!;
      expect(b).toEqual(a);
      if (JSON.stringify(other.linkStats()) !== JSON.stringify(a)) differs++;
    }
    const stats = s.linkStats()!;
    // every tick alike, and the trace is not trivial: bursts lost some, jitter spread the ages
    expect(stats.sent).toBe(n * (n - 1) * 100);
    expect(1 - stats.delivered / stats.sent).toBeGreaterThan(0.1);
    expect(stats.p95Age).toBeGreaterThan(stats.meanAge);
    expect(differs).toBeGreaterThan(400);
  });

  it('a zero model keeps the shared-pair path bit for bit, and simulates nothing', () => {
    const fly = (comms: ConvoyComms | undefined, exactPhi = false) => {
      const s = new ConvoySwarm({ n: 40, params: DEFAULT_CONVOY_PARAMS, route: ROUTE, speed: 40, maxAccel: 3, maxSpeed: 60, comms, exactPhi });
      const rng = new Rng(9);
      for (let i = 0; i < 40; i++) {
        s.pos[3 * i] = rng.range(0, 600);
        s.pos[3 * i + 1] = rng.range(0, 600);
        s.pos[3 * i + 2] = 150;
        s.vel[3 * i] = rng.range(20, 40);
      }
      for (let t = 0; t < 200; t++) s.step(DT);
      return s;
    };
    const plain = fly(undefined);
    for (const zero of [{}, { delay: 0, jitter: 0, loss: { kind: 'independent' as const, p: 0 }, seed: 9 }, { byType: { quadrotor: { delay: 1 } } }]) {
      const s = fly(zero);
      expect(Array.from(s.pos)).toEqual(Array.from(plain.pos));
      expect(Array.from(s.vel)).toEqual(Array.from(plain.vel));
      expect(s.linkStats()).toBeUndefined();
    }
    // a real model does change the flight
    expect(Array.from(fly({ delay: 0.5 }).pos)).not.toEqual(Array.from(plain.pos));
  });

  it('hears nobody beyond the range: a follower out of range flies blind', () => {
    const near = swarm({ range: 1e6 });
    const far = swarm({ range: 1 });
    const plain = swarm(undefined);
    near.step(DT);
    far.step(DT);
    plain.step(DT);
    // the first states arrive at once (no delay), so within range it is the perfect-link step
    for (let d = 0; d < 3 * near.n; d++) expect(near.acceleration[d]).toBeCloseTo(plain.acceleration[d], 9);
    expect(Math.max(...Array.from(plain.acceleration).map(Math.abs))).toBeGreaterThan(0.5);
    expect(Array.from(far.acceleration).every((a) => a === 0)).toBe(true);
    expect(far.linkStats()!.delivered).toBe(0);
  });

  it('the same seed gives the same flight; another seed another', () => {
    const comms: ConvoyComms = { delay: 0.2, loss: { kind: 'independent', p: 0.3 }, noise: { position: 1, velocity: 0 }, seed: 3 };
    const fly = (c: ConvoyComms) => {
      const s = swarm(c, { gains: {} });
      for (let t = 0; t < 300; t++) s.step(DT);
      return Array.from(s.pos);
    };
    const a = fly(comms);
    expect(fly(comms)).toEqual(a);
    expect(fly({ ...comms, seed: 4 })).not.toEqual(a);
  });

  it('rejects a bad model, too many agents and a changed time step, naming the problem', () => {
    expect(() => swarm({ delay: -1 })).toThrow(/comms\.delay/);
    expect(() => swarm({ loss: { kind: 'gilbert-elliott', p: 0.1, r: 0 } })).toThrow(/comms\.loss\.r/);
    expect(() => swarm({ delay: 0.1 }, { n: MAX_COMMS_AGENTS + 1 })).toThrow(new RegExp(`n <= ${MAX_COMMS_AGENTS}`));
    expect(() => new ConvoySwarm({ n: 3, params: SUM, route: ROUTE, speed: 40, maxAccel: 3, maxSpeed: 60, comms: { delay: 0.1 }, staleAfter: -1 })).toThrow(/staleAfter/);
    const s = swarm({ delay: 0.1 });
    s.step(DT);
    expect(() => s.step(0.01)).toThrow(/dt must stay 0.02/);
  });
});
