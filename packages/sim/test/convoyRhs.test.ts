import type { ConvoyParams, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { type ConvoyGains, DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { convoyRhs } from '../src/convoyRhs';
import { ConvoySwarm } from '../src/convoySwarm';
import { PHI_TABLE_ERROR, phi } from '../src/phi';
import { Rng } from '../src/rng';

// The model's implementations against the reference right-hand side of eq. (1), and the model's
// properties checked on that reference.

/** Every l_i term off: what is left is eq. (1)'s consensus term. */
const NO_L: ConvoyGains = { kLeader: 0, kFollow: 0, kSpacing: 0, kAltitude: 0, kCohesion: 0, kRepulsion: 0, repulsionRange: 0, kClosing: 0 };

/** zeta of the 'all' graph: everyone hears everyone else, the leader (index `leader`) hears nobody. */
function zetaAll(n: number, leader: number): number[][] {
  return Array.from({ length: n }, (_, i) => Array.from({ length: n }, (_, j) => (i === j || i === leader ? 0 : 1)));
}

interface Config {
  positions: Vec3[];
  velocities: Vec3[];
}

/** Agents scattered over a square of side `extent`, so some pairs lie within sigma/2, some in the band, some beyond. */
function randomConfig(rng: Rng, n: number, extent: number): Config {
  const positions: Vec3[] = [];
  const velocities: Vec3[] = [];
  for (let i = 0; i < n; i++) {
    positions.push([rng.range(0, extent), rng.range(0, extent), rng.range(120, 220)]);
    velocities.push([rng.range(-15, 15), rng.range(-15, 15), rng.range(-2, 2)]);
  }
  return { positions, velocities };
}

/** Largest |a - ref| / max(|ref|, floor) over the agents. */
function worstRelative(a: readonly Vec3[], ref: readonly Vec3[], floor = 1e-3): number {
  let worst = 0;
  for (let i = 0; i < ref.length; i++) {
    const e = Math.hypot(a[i][0] - ref[i][0], a[i][1] - ref[i][1], a[i][2] - ref[i][2]);
    worst = Math.max(worst, e / Math.max(Math.hypot(...ref[i]), floor));
  }
  return worst;
}

function swarmAccelerations(cfg: Config, params: ConvoyParams, exactPhi: boolean): Vec3[] {
  const n = cfg.positions.length;
  const swarm = new ConvoySwarm({ n, params, gains: NO_L, route: [[0, 0, 150], [1e5, 0, 150]], speed: 40, maxAccel: 1e9, maxSpeed: 1e9, exactPhi });
  for (let i = 0; i < n; i++) {
    for (let d = 0; d < 3; d++) {
      swarm.pos[3 * i + d] = cfg.positions[i][d];
      swarm.vel[3 * i + d] = cfg.velocities[i][d];
    }
  }
  swarm.step(0.02);
  const acc = swarm.acceleration;
  return Array.from({ length: n }, (_, i) => [acc[3 * i], acc[3 * i + 1], acc[3 * i + 2]] as Vec3);
}

function hostAccelerations(cfg: Config, params: ConvoyParams): Vec3[] {
  const host = new AgentHost({ convoyGains: NO_L });
  const ids = cfg.positions.map((_, i) => `a${i}`);
  ids.forEach((id, i) => host.spawn({ id, type: 'vtol', position: cfg.positions[i], velocity: cfg.velocities[i] }));
  const route: Vec3[] = [[0, 0, 150], [1e5, 0, 150]];
  host.setConvoy({ id: 'c', leaderId: ids[0], members: ids, nominalRoute: route, route, revision: 0, params, speed: 40, status: 'enroute' });
  for (const id of ids) host.command(id, { kind: 'convoy', convoyId: 'c' });
  host.step();
  return ids.map((id) => host.convoyCommand(id)!);
}

describe('convoyRhs', () => {
  it("gives the paper's figure: velocities 0, 1, 2 within sigma/2 give the first agent 3 m/s^2", () => {
    const a = convoyRhs({
      positions: [[0, 0, 0], [10, 0, 0], [0, 10, 0]],
      velocities: [[0, 0, 0], [1, 0, 0], [2, 0, 0]],
      beta: 1,
      sigma: 250,
      zeta: [[0, 1, 1], [1, 0, 1], [1, 1, 0]],
    });
    expect(a[0]).toEqual([3, 0, 0]);
    expect(a[1]).toEqual([0, 0, 0]);
    expect(a[2]).toEqual([-3, 0, 0]);
  });

  it('names the field of malformed input', () => {
    const ok = { positions: [[0, 0, 0]], velocities: [[0, 0, 0]], beta: 1, sigma: 10, zeta: [[0]] };
    expect(() => convoyRhs({ ...ok, sigma: 0 })).toThrow(/sigma must be a positive/);
    expect(() => convoyRhs({ ...ok, velocities: [] })).toThrow(/velocities has 0 rows/);
    expect(() => convoyRhs({ ...ok, zeta: [[0, 1]] })).toThrow(/zeta.0 has 2 entries, expected 1/);
    expect(() => convoyRhs({ ...ok, positions: [[0, 0]] })).toThrow(/positions.0 must be/);
  });
});

describe('coupling', () => {
  // A leader far away (beyond sigma, so it adds nothing) and three followers within sigma/2.
  function threeFollowers(coupling: 'sum' | 'mean'): Vec3 {
    const host = new AgentHost({ convoyGains: NO_L });
    host.spawn({ id: 'L', type: 'vtol', position: [5000, 0, 150] });
    host.spawn({ id: 'f0', type: 'vtol', position: [0, 0, 150], velocity: [0, 0, 0] });
    host.spawn({ id: 'f1', type: 'vtol', position: [20, 0, 150], velocity: [1, 0, 0] });
    host.spawn({ id: 'f2', type: 'vtol', position: [0, 20, 150], velocity: [2, 0, 0] });
    const route: Vec3[] = [[0, 0, 150], [1e4, 0, 150]];
    const members = ['L', 'f0', 'f1', 'f2'];
    host.setConvoy({ id: 'c', leaderId: 'L', members, nominalRoute: route, route, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS, coupling }, speed: 40, status: 'enroute' });
    for (const id of members) host.command(id, { kind: 'convoy', convoyId: 'c' });
    host.step();
    return host.convoyCommand('f0')!;
  }

  it("'sum' is eq. (1) as written (3 m/s^2), 'mean' divides by n_i (1.5 m/s^2)", () => {
    expect(threeFollowers('sum')[0]).toBeCloseTo(3, 12);
    expect(threeFollowers('mean')[0]).toBeCloseTo(1.5, 12);
  });

  it('leaves the default (mean) unchanged when coupling is absent', () => {
    const { coupling: _, ...params } = { ...DEFAULT_CONVOY_PARAMS, coupling: 'mean' as const };
    const cfg = randomConfig(new Rng(5), 12, 400);
    expect(hostAccelerations(cfg, params)).toEqual(hostAccelerations(cfg, { ...params, coupling: 'mean' }));
  });
});

describe('ConvoySwarm and AgentHost against convoyRhs (coupling sum, l_i off)', () => {
  const params: ConvoyParams = { ...DEFAULT_CONVOY_PARAMS, coupling: 'sum' };

  it('ConvoySwarm with exact phi agrees to 1e-9 relative on random configurations', () => {
    const rng = new Rng(16);
    let worst = 0;
    for (let trial = 0; trial < 20; trial++) {
      const n = 5 + Math.floor(rng.next() * 300);
      const cfg = randomConfig(rng, n, 200 + rng.next() * 2500);
      const ref = convoyRhs({ ...cfg, beta: params.beta, sigma: params.sigma, zeta: zetaAll(n, 0) });
      worst = Math.max(worst, worstRelative(swarmAccelerations(cfg, params, true), ref));
    }
    expect(worst).toBeLessThan(1e-9);
  });

  it('ConvoySwarm with the phi table stays within the table error bound', () => {
    const cfg = randomConfig(new Rng(17), 300, 1500);
    const ref = convoyRhs({ ...cfg, beta: params.beta, sigma: params.sigma, zeta: zetaAll(300, 0) });
    const a = swarmAccelerations(cfg, params, false);
    // |error| <= beta * sum_j PHI_TABLE_ERROR * |v_j - v_i| over the neighbours of i.
    for (let i = 0; i < 300; i++) {
      let bound = 0;
      for (let j = 0; j < 300; j++) {
        if (j === i || i === 0) continue;
        const s = Math.hypot(cfg.positions[i][0] - cfg.positions[j][0], cfg.positions[i][1] - cfg.positions[j][1], cfg.positions[i][2] - cfg.positions[j][2]);
        if (s < params.sigma) bound += PHI_TABLE_ERROR * Math.hypot(cfg.velocities[j][0] - cfg.velocities[i][0], cfg.velocities[j][1] - cfg.velocities[i][1], cfg.velocities[j][2] - cfg.velocities[i][2]);
      }
      const e = Math.hypot(a[i][0] - ref[i][0], a[i][1] - ref[i][1], a[i][2] - ref[i][2]);
      expect(e).toBeLessThanOrEqual(params.beta * bound + 1e-12);
    }
  });

  it('AgentHost agrees to 1e-9 relative, with and without its spatial hash (> 32 members)', () => {
    const rng = new Rng(18);
    let worst = 0;
    for (let trial = 0; trial < 12; trial++) {
      const n = trial % 2 === 0 ? 3 + Math.floor(rng.next() * 28) : 33 + Math.floor(rng.next() * 150);
      const cfg = randomConfig(rng, n, 200 + rng.next() * 1500);
      const ref = convoyRhs({ ...cfg, beta: params.beta, sigma: params.sigma, zeta: zetaAll(n, 0) });
      worst = Math.max(worst, worstRelative(hostAccelerations(cfg, params), ref));
    }
    expect(worst).toBeLessThan(1e-9);
  });

  it("'mean' is the reference divided by n_i", () => {
    const cfg = randomConfig(new Rng(19), 40, 600);
    const ref = convoyRhs({ ...cfg, beta: 1, sigma: 250, zeta: zetaAll(40, 0) });
    const mean = hostAccelerations(cfg, { ...DEFAULT_CONVOY_PARAMS, coupling: 'mean' });
    const scaled = ref.map((a, i) => {
      let n = 0;
      for (let j = 0; j < 40; j++) if (j !== i && Math.hypot(cfg.positions[i][0] - cfg.positions[j][0], cfg.positions[i][1] - cfg.positions[j][1], cfg.positions[i][2] - cfg.positions[j][2]) < 250) n++;
      return (i === 0 || n === 0 ? [0, 0, 0] : a.map((x) => x / n)) as Vec3;
    });
    expect(worstRelative(mean, scaled)).toBeLessThan(1e-9);
  });
});

describe('properties of eq. (1)', () => {
  /** Explicit Euler on x' = v, v' = convoyRhs. */
  function integrate(cfg: Config, zeta: number[][], beta: number, sigma: number, seconds: number, dt = 0.01): Config {
    const positions = cfg.positions.map((p) => [...p] as Vec3);
    const velocities = cfg.velocities.map((v) => [...v] as Vec3);
    for (let t = 0; t < Math.round(seconds / dt); t++) {
      const a = convoyRhs({ positions, velocities, beta, sigma, zeta });
      for (let i = 0; i < positions.length; i++) {
        for (let d = 0; d < 3; d++) {
          positions[i][d] += velocities[i][d] * dt;
          velocities[i][d] += a[i][d] * dt;
        }
      }
    }
    return { positions, velocities };
  }

  const mean = (vs: readonly Vec3[]): Vec3 => [0, 1, 2].map((d) => vs.reduce((s, v) => s + v[d], 0) / vs.length) as Vec3;

  it('with symmetric zeta the mean velocity is conserved', () => {
    const rng = new Rng(21);
    for (let trial = 0; trial < 5; trial++) {
      const n = 8 + trial * 4;
      const cfg = randomConfig(rng, n, 400);
      // a random symmetric graph
      const zeta = Array.from({ length: n }, () => new Array<number>(n).fill(0));
      for (let i = 0; i < n; i++) for (let j = i + 1; j < n; j++) if (rng.next() < 0.5) zeta[i][j] = zeta[j][i] = 1;
      const sum = convoyRhs({ ...cfg, beta: 1, sigma: 250, zeta }).reduce((s, a) => [s[0] + a[0], s[1] + a[1], s[2] + a[2]], [0, 0, 0]);
      for (const x of sum) expect(Math.abs(x)).toBeLessThan(1e-10);
      const before = mean(cfg.velocities);
      const after = mean(integrate(cfg, zeta, 1, 250, 5).velocities);
      for (let d = 0; d < 3; d++) expect(after[d]).toBeCloseTo(before[d], 10);
    }
  });

  it('a connected group within sigma/2 reaches velocity consensus (complete graph and a chain)', () => {
    const rng = new Rng(22);
    const n = 7;
    const cfg: Config = { positions: [], velocities: [] };
    for (let i = 0; i < n; i++) {
      cfg.positions.push([rng.range(0, 30), rng.range(0, 30), 150]);
      cfg.velocities.push([rng.range(-1, 1), rng.range(-1, 1), rng.range(-0.2, 0.2)]);
    }
    const complete = Array.from({ length: n }, (_, i) => Array.from({ length: n }, (_, j) => (i === j ? 0 : 1)));
    const chain = Array.from({ length: n }, (_, i) => Array.from({ length: n }, (_, j) => (j === i - 1 ? 1 : 0)));
    for (const zeta of [complete, chain]) {
      const end = integrate(cfg, zeta, 1, 250, 30);
      // still within sigma/2 of each other, so phi = 1 throughout
      for (const p of end.positions) for (const q of end.positions) expect(Math.hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2])).toBeLessThan(125);
      const spread = Math.max(...end.velocities.map((v) => Math.hypot(v[0] - end.velocities[0][0], v[1] - end.velocities[0][1], v[2] - end.velocities[0][2])));
      expect(spread).toBeLessThan(1e-4);
    }
  });

  it('nobody beyond sigma has any influence', () => {
    const rng = new Rng(23);
    const cfg = randomConfig(rng, 30, 800);
    // agent 29 moved to exactly sigma from agent 1 and far from everyone else would be a special case;
    // instead: change the velocity of every agent beyond sigma of agent 1 and see agent 1 unchanged.
    const zeta = zetaAll(30, 0);
    const before = convoyRhs({ ...cfg, beta: 1, sigma: 250, zeta });
    const velocities = cfg.velocities.map((v, j) => {
      const s = Math.hypot(cfg.positions[1][0] - cfg.positions[j][0], cfg.positions[1][1] - cfg.positions[j][1], cfg.positions[1][2] - cfg.positions[j][2]);
      return (s >= 250 ? [v[0] + 100, v[1] - 50, v[2] + 7] : v) as Vec3;
    });
    const far = velocities.filter((v, j) => v !== cfg.velocities[j]).length;
    expect(far).toBeGreaterThan(5);
    expect(convoyRhs({ ...cfg, velocities, beta: 1, sigma: 250, zeta })[1]).toEqual(before[1]);
    // the same through both implementations
    const params: ConvoyParams = { ...DEFAULT_CONVOY_PARAMS, coupling: 'sum' };
    expect(hostAccelerations({ ...cfg, velocities }, params)[1]).toEqual(hostAccelerations(cfg, params)[1]);
    expect(swarmAccelerations({ ...cfg, velocities }, params, false)[1]).toEqual(swarmAccelerations(cfg, params, false)[1]);
  });

  it('phi is C1 at sigma/2 and vanishes at sigma', () => {
    const sigma = 250;
    const h = 1e-4;
    const half = sigma / 2;
    expect(phi(half, sigma)).toBe(1);
    const left = (phi(half, sigma) - phi(half - h, sigma)) / h;
    const right = (phi(half + h, sigma) - phi(half, sigma)) / h;
    expect(left).toBe(0);
    expect(Math.abs(right)).toBeLessThan(1e-6); // slope 0 on the right: phi - 1 = O(h^2)
    // the slope is continuous across sigma/2 and tends to 0 at sigma
    const slope = (s: number) => (phi(s + h, sigma) - phi(s - h, sigma)) / (2 * h);
    expect(Math.abs(slope(half + 1e-3))).toBeLessThan(1e-4);
    expect(phi(sigma, sigma)).toBe(0);
    expect(phi(sigma + 1, sigma)).toBe(0);
    expect(phi(sigma - 1e-3, sigma)).toBeLessThan(1e-100);
    expect(Math.abs(slope(sigma - 0.5))).toBeLessThan(1e-20);
    // and convoyRhs's own phi agrees with phi.ts across the band
    for (let s = 0; s < 1.1 * sigma; s += 3.7) {
      const a = convoyRhs({ positions: [[0, 0, 0], [s, 0, 0]], velocities: [[0, 0, 0], [1, 0, 0]], beta: 1, sigma, zeta: [[0, 1], [0, 0]] });
      expect(a[0][0]).toBe(phi(s, sigma));
    }
  });
});
