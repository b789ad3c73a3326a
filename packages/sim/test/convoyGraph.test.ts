import type { ConvoyGraph, ConvoyParams, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { type ConvoyGains, DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { fillZeta } from '../src/convoyGraph';
import { convoyRhs } from '../src/convoyRhs';
import { ConvoySwarm } from '../src/convoySwarm';
import { Rng } from '../src/rng';

// Each connection graph, through ConvoySwarm and AgentHost, against convoyRhs with the zeta matrix
// the graph stands for, built here from its definition.

const NO_L: ConvoyGains = { kLeader: 0, kFollow: 0, kSpacing: 0, kAltitude: 0, kCohesion: 0, kRepulsion: 0, repulsionRange: 0, kClosing: 0 };

function referenceZeta(graph: ConvoyGraph, positions: readonly Vec3[]): number[][] {
  const n = positions.length;
  const z = Array.from({ length: n }, () => new Array<number>(n).fill(0));
  for (let i = 1; i < n; i++) {
    if (graph.kind === 'all') for (let j = 0; j < n; j++) z[i][j] = j === i ? 0 : 1;
    if (graph.kind === 'leader') z[i][0] = 1;
    if (graph.kind === 'chain') z[i][i - 1] = 1;
    if (graph.kind === 'nearest') {
      const d = (j: number) => Math.hypot(positions[i][0] - positions[j][0], positions[i][1] - positions[j][1], positions[i][2] - positions[j][2]);
      const others = [...Array(n).keys()].filter((j) => j !== i).sort((a, b) => d(a) - d(b) || a - b);
      for (const j of others.slice(0, graph.k)) z[i][j] = 1;
    }
  }
  if (graph.kind === 'edges') for (const [from, to] of graph.edges) z[Number(to)][Number(from)] = 1;
  return z;
}

function config(rng: Rng, n: number): { positions: Vec3[]; velocities: Vec3[] } {
  const positions: Vec3[] = [];
  const velocities: Vec3[] = [];
  for (let i = 0; i < n; i++) {
    positions.push([rng.range(0, 700), rng.range(0, 700), rng.range(120, 200)]);
    velocities.push([rng.range(-10, 10), rng.range(-10, 10), rng.range(-1, 1)]);
  }
  return { positions, velocities };
}

function randomEdges(rng: Rng, n: number, count: number): [string, string][] {
  const edges: [string, string][] = [];
  while (edges.length < count) {
    const from = Math.floor(rng.next() * n);
    const to = 1 + Math.floor(rng.next() * (n - 1));
    if (from !== to) edges.push([String(from), String(to)]);
  }
  return edges;
}

function relErr(a: readonly Vec3[], ref: readonly Vec3[]): number {
  let worst = 0;
  for (let i = 0; i < ref.length; i++) {
    const e = Math.hypot(a[i][0] - ref[i][0], a[i][1] - ref[i][1], a[i][2] - ref[i][2]);
    worst = Math.max(worst, e / Math.max(Math.hypot(...ref[i]), 1e-3));
  }
  return worst;
}

describe('connection graphs against convoyRhs (coupling sum, l_i off)', () => {
  const params: ConvoyParams = { ...DEFAULT_CONVOY_PARAMS, coupling: 'sum' };
  const rng = new Rng(31);
  const n = 40;
  const graphs: ConvoyGraph[] = [{ kind: 'all' }, { kind: 'leader' }, { kind: 'chain' }, { kind: 'nearest', k: 3 }, { kind: 'edges', edges: randomEdges(rng, n, 120) }];

  for (const graph of graphs) {
    it(`${graph.kind}: ConvoySwarm and AgentHost agree to 1e-9 relative`, () => {
      const cfg = config(rng, n);
      const ref = convoyRhs({ ...cfg, beta: params.beta, sigma: params.sigma, zeta: referenceZeta(graph, cfg.positions) });
      const p = { ...params, graph };
      const swarm = new ConvoySwarm({ n, params: p, gains: NO_L, route: [[0, 0, 150], [1e5, 0, 150]], speed: 40, maxAccel: 1e9, maxSpeed: 1e9, exactPhi: true });
      for (let i = 0; i < n; i++) for (let d = 0; d < 3; d++) {
        swarm.pos[3 * i + d] = cfg.positions[i][d];
        swarm.vel[3 * i + d] = cfg.velocities[i][d];
      }
      swarm.step(0.02);
      const sa = Array.from({ length: n }, (_, i) => [swarm.acceleration[3 * i], swarm.acceleration[3 * i + 1], swarm.acceleration[3 * i + 2]] as Vec3);
      expect(relErr(sa, ref)).toBeLessThan(1e-9);

      const host = new AgentHost({ convoyGains: NO_L });
      const ids = cfg.positions.map((_, i) => String(i));
      ids.forEach((id, i) => host.spawn({ id, type: 'vtol', position: cfg.positions[i], velocity: cfg.velocities[i] }));
      const route: Vec3[] = [[0, 0, 150], [1e5, 0, 150]];
      host.setConvoy({ id: 'c', leaderId: '0', members: ids, nominalRoute: route, route, revision: 0, params: p, speed: 40, status: 'enroute' });
      for (const id of ids) host.command(id, { kind: 'convoy', convoyId: 'c' });
      host.step();
      expect(relErr(ids.map((id) => host.convoyCommand(id)!), ref)).toBeLessThan(1e-9);
      // the graph changes something, except for 'all'
      const all = convoyRhs({ ...cfg, beta: params.beta, sigma: params.sigma, zeta: referenceZeta({ kind: 'all' }, cfg.positions) });
      if (graph.kind !== 'all') expect(relErr(ref, all)).toBeGreaterThan(1e-3);
    });
  }

  it('repulsion acts between members the graph does not connect', () => {
    const host = new AgentHost();
    host.spawn({ id: 'L', type: 'vtol', position: [0, 0, 150] });
    host.spawn({ id: 'a', type: 'vtol', position: [500, 0, 150] });
    host.spawn({ id: 'b', type: 'vtol', position: [510, 0, 150] });
    const route: Vec3[] = [[0, 0, 150], [1e4, 0, 150]];
    host.setConvoy({ id: 'c', leaderId: 'L', members: ['L', 'a', 'b'], nominalRoute: route, route, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS, graph: { kind: 'leader' } }, speed: 40, status: 'enroute' });
    for (const id of ['L', 'a', 'b']) host.command(id, { kind: 'convoy', convoyId: 'c' });
    host.step();
    expect(host.convoyCommand('a')![0]).toBeLessThan(-1); // pushed west, away from b
    expect(host.convoyCommand('b')![0]).toBeGreaterThan(1);
  });
});

describe('graph checks and the chain', () => {
  const route: Vec3[] = [[0, 0, 150], [1e4, 0, 150]];
  const plan = (graph: ConvoyGraph) => ({ id: 'c', leaderId: 'L', members: ['L', 'a', 'b'], nominalRoute: route, route, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS, graph }, speed: 40, status: 'enroute' as const });

  it('rejects edges that name a non-member or lead into the leader, naming the edge', () => {
    const host = new AgentHost();
    expect(() => host.setConvoy(plan({ kind: 'edges', edges: [['a', 'b'], ['x', 'a']] }))).toThrow("setConvoy: params.graph.edges.1.0: 'x' is not a member");
    expect(() => host.setConvoy(plan({ kind: 'edges', edges: [['a', 'L']] }))).toThrow("params.graph.edges.0.1: the leader 'L' hears nobody");
    expect(() => host.setConvoy(plan({ kind: 'nearest', k: 0 }))).toThrow(/params.graph.k/);
    expect(() => host.setConvoy(plan({ kind: 'edges', edges: [['b', 'a']] }))).not.toThrow();
  });

  it('runs the chain leader first, then members in order; an unknown member breaks its links', () => {
    const out = new Uint8Array(9);
    const pos = new Float64Array(9);
    // members listed with the leader last: the chain is L <- a <- b
    fillZeta({ kind: 'chain' }, ['a', 'b', 'L'], 3, 2, ['a', 'b', 'L'], 'L', pos, out);
    expect([...out]).toEqual([0, 0, 1, 1, 0, 0, 0, 0, 0]);
    // 'a' unknown here: b's link (to a) is gone, nothing else appears
    fillZeta({ kind: 'chain' }, ['b', 'L'], 2, 1, ['a', 'b', 'L'], 'L', pos, out);
    expect([...out.subarray(0, 4)]).toEqual([0, 0, 0, 0]);
  });
});
