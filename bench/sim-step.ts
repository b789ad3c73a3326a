// Convoy step cost: the N-convoy model over N agents with its neighbour list (pairs within sigma + skin, reused across steps; see packages/sim/README.md),
// next to the same pair maths over all pairs i < j, in the same run. Also
// AgentHost.step with full vehicle models (1,000 agents, a 200-taxi convoy, and 10,000 mixed agents
// with publication). Prints medians (ms/step, wall and CPU of this process),
// the ratio naive/hash and the per-agent CPU cost against N = 100 (1.0 = linear in N).
// Run: node --import tsx bench/sim-step.ts
import { mkdirSync, writeFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import type { ConvoyComms } from '@cam/protocol';
import { AgentHost, ConvoySwarm, DEFAULT_CONVOY_PARAMS, Rng } from '@cam/sim';
import { median } from './lib/stats';

const DT = 0.02;

/** A convoy laid out on a jittered grid at the desired spacing: ~30 neighbours within sigma each. */
function swarm(n: number, comms?: ConvoyComms): ConvoySwarm {
  const params = { ...DEFAULT_CONVOY_PARAMS };
  const s = new ConvoySwarm({ n, params, route: [[0, 0, 150], [1e6, 0, 150]], speed: 40, maxAccel: 3, maxSpeed: 60, comms });
  const rng = new Rng(n);
  const side = Math.ceil(Math.sqrt(n));
  for (let i = 0; i < n; i++) {
    s.pos[3 * i] = (i % side) * params.spacing + rng.range(-10, 10);
    s.pos[3 * i + 1] = Math.floor(i / side) * params.spacing + rng.range(-10, 10);
    s.pos[3 * i + 2] = 150 + rng.range(-5, 5);
    s.vel[3 * i] = 30 + rng.range(-3, 3);
    s.vel[3 * i + 1] = rng.range(-3, 3);
  }
  return s;
}

/** Median wall time per call, ms; and median CPU time of this process per call (it shows contention). */
function timeSteps(run: () => void, iterations: number, warmup: number): { wall: number; cpu: number } {
  for (let i = 0; i < warmup; i++) run();
  const wall: number[] = [];
  const cpu: number[] = [];
  for (let i = 0; i < iterations; i++) {
    const c0 = process.cpuUsage();
    const t0 = process.hrtime.bigint();
    run();
    wall.push(Number(process.hrtime.bigint() - t0) / 1e6);
    const c = process.cpuUsage(c0);
    cpu.push((c.user + c.system) / 1e3);
  }
  return { wall: median(wall), cpu: median(cpu) };
}

interface Row {
  n: number;
  neighbours: number;
  hashMs: number;
  hashCpuMs: number;
  naiveMs: number;
  naiveCpuMs: number;
  ratio: number;
  perAgentUs: number;
  perAgentCpuUs: number;
}

/** Mean number of other agents within sigma. */
function meanNeighbours(s: ConvoySwarm): number {
  const sigma = s.options.params.sigma;
  let total = 0;
  const probe = Math.min(s.n, 500);
  for (let i = 0; i < probe; i++) {
    for (let j = 0; j < s.n; j++) {
      if (j !== i && Math.hypot(s.pos[3 * i] - s.pos[3 * j], s.pos[3 * i + 1] - s.pos[3 * j + 1], s.pos[3 * i + 2] - s.pos[3 * j + 2]) < sigma) total++;
    }
  }
  return total / probe;
}

const plan: { n: number; hashIters: number; naiveIters: number }[] = [
  { n: 100, hashIters: 400, naiveIters: 400 },
  { n: 1_000, hashIters: 200, naiveIters: 40 },
  { n: 10_000, hashIters: 100, naiveIters: 3 },
];

const rows: Row[] = [];
for (const { n, hashIters, naiveIters } of plan) {
  const hashed = swarm(n);
  const neighbours = meanNeighbours(hashed);
  const hash = timeSteps(() => hashed.step(DT, false), hashIters, Math.min(50, hashIters));
  const naive = swarm(n);
  const naiveTimes = timeSteps(() => naive.step(DT, true), naiveIters, 1);
  const naiveMs = naiveTimes.wall;
  rows.push({ n, neighbours, hashMs: hash.wall, hashCpuMs: hash.cpu, naiveMs, naiveCpuMs: naiveTimes.cpu, ratio: naiveMs / hash.wall, perAgentUs: (hash.wall * 1000) / n, perAgentCpuUs: (hash.cpu * 1000) / n });
}

console.log(`convoy step (N-convoy model + point-mass integration), medians; load average ${loadavg()[0].toFixed(1)} on ${cpus().length} CPUs`);
console.log('       N  k(<sigma)  hash ms/step  (cpu ms)  naive ms/step  (cpu ms)  naive/hash  hash us/agent  (cpu us)  cpu us/agent vs N=100');
for (const r of rows) {
  console.log(
    `${String(r.n).padStart(8)}  ${r.neighbours.toFixed(1).padStart(9)}  ${r.hashMs.toFixed(4).padStart(12)}  ${r.hashCpuMs.toFixed(3).padStart(8)}  ${r.naiveMs.toFixed(4).padStart(13)}  ${r.naiveCpuMs.toFixed(3).padStart(8)}  ${r.ratio.toFixed(1).padStart(10)}  ${r.perAgentUs.toFixed(3).padStart(13)}  ${r.perAgentCpuUs.toFixed(3).padStart(8)}  ${(r.perAgentCpuUs / rows[0].perAgentCpuUs).toFixed(2).padStart(21)}`,
  );
}

// ConvoySwarm through a communication model (per-receiver views, n (n - 1) links stepped) next to
// the shared-pair path, N = 100.
const LINKS: ConvoyComms = { delay: 0.5, jitter: 0.2, rate: 10, loss: { kind: 'gilbert-elliott', p: 0.02, r: 0.2 }, seed: 1 };
const linked = swarm(100, LINKS);
const linkedMs = timeSteps(() => linked.step(DT, false), 200, 50);
const shared = swarm(100);
const sharedMs = timeSteps(() => shared.step(DT, false), 200, 50);
console.log(`ConvoySwarm N = 100 through links (delay 0.5 s, jitter, bursts, 10 Hz): ${linkedMs.wall.toFixed(3)} ms/step median (cpu ${linkedMs.cpu.toFixed(3)}); shared-pair path ${sharedMs.wall.toFixed(4)} ms (${(linkedMs.wall / sharedMs.wall).toFixed(0)} x)`);

// AgentHost with full vehicle models: 1,000 agents (hold, waypoints, velocity) and a 200-taxi convoy.
const host = new AgentHost();
const rng = new Rng(3);
for (let i = 0; i < 1_000; i++) {
  const id = `a${i}`;
  host.spawn({ id, type: i % 2 ? 'vtol' : 'quadrotor', position: [rng.range(-5000, 5000), rng.range(-5000, 5000), rng.range(50, 300)] });
  if (i % 3 === 1) host.command(id, { kind: 'waypoints', waypoints: [[rng.range(-5000, 5000), rng.range(-5000, 5000), 200], [0, 0, 150]], loop: true });
  if (i % 3 === 2) host.command(id, { kind: 'velocity', velocity: [rng.range(-10, 10), rng.range(-10, 10), 0] });
}
const hostMs = timeSteps(() => host.step(), 200, 50).wall;
const convoyHost = new AgentHost();
const members: string[] = [];
for (let i = 0; i < 200; i++) {
  const id = `t${i}`;
  members.push(id);
  convoyHost.spawn({ id, type: 'vtol', position: [(i % 15) * 80, Math.floor(i / 15) * 80, 150] });
}
const route: [number, number, number][] = [[0, 0, 150], [1e6, 0, 150]];
convoyHost.setConvoy({ id: 'c', leaderId: 't0', members, nominalRoute: route, route, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS }, speed: 40, status: 'enroute' });
for (const id of members) convoyHost.command(id, { kind: 'convoy', convoyId: 'c' });
const convoyHostMs = timeSteps(() => convoyHost.step(), 200, 50).wall;
console.log(`AgentHost.step, 1,000 agents (hold / waypoints / velocity): ${hostMs.toFixed(3)} ms/step median (${((hostMs * 1000) / 1000).toFixed(2)} us/agent)`);
console.log(`AgentHost.step, one 200-taxi convoy:                         ${convoyHostMs.toFixed(3)} ms/step median (${((convoyHostMs * 1000) / 200).toFixed(2)} us/agent)`);

// AgentHost with the full vehicle models at 10,000 mixed agents over a 20 km square: half VTOL air
// taxis, half quadrotors; 2,000 each holding, flying a waypoint loop, flying a velocity, climbing
// (take-off to 150 m from the ground), and 2,000 VTOLs in 20 convoys of 100; published at 10 Hz.
// One step is host.step() then host.takeDue() (what a worker does per tick), timed after a
// warm-up that takes every agent through its first mode changes.
const mixed = new AgentHost();
const mixedRng = new Rng(5);
const MIXED_N = 10_000;
const CONVOYS = 20;
const CONVOY_SIZE = 100;
const free = MIXED_N - CONVOYS * CONVOY_SIZE;
for (let i = 0; i < free; i++) {
  const id = `m${i}`;
  const kind = i % 4;
  const type = i % 2 ? 'vtol' : 'quadrotor';
  const position: [number, number, number] = [mixedRng.range(-10_000, 10_000), mixedRng.range(-10_000, 10_000), kind === 3 ? 0 : mixedRng.range(50, 300)];
  mixed.spawn({ id, type, position });
  if (kind === 1) mixed.command(id, { kind: 'waypoints', waypoints: [[mixedRng.range(-10_000, 10_000), mixedRng.range(-10_000, 10_000), 200], [position[0], position[1], 150]], loop: true });
  if (kind === 2) mixed.command(id, { kind: 'velocity', velocity: [mixedRng.range(-10, 10), mixedRng.range(-10, 10), 0] });
  if (kind === 3) mixed.command(id, { kind: 'takeoff', altitude: 150 });
}
for (let c = 0; c < CONVOYS; c++) {
  const ids: string[] = [];
  const x0 = mixedRng.range(-8_000, 8_000);
  const y0 = mixedRng.range(-8_000, 8_000);
  for (let k = 0; k < CONVOY_SIZE; k++) {
    const id = `c${c}-${k}`;
    ids.push(id);
    mixed.spawn({ id, type: 'vtol', position: [x0 + (k % 10) * 80, y0 + Math.floor(k / 10) * 80, 150] });
  }
  const heading = mixedRng.range(0, 2 * Math.PI);
  const path: [number, number, number][] = [[x0, y0, 150], [x0 + 1e5 * Math.cos(heading), y0 + 1e5 * Math.sin(heading), 150]];
  mixed.setConvoy({ id: `c${c}`, leaderId: ids[0], members: ids, nominalRoute: path, route: path, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS }, speed: 40, status: 'enroute' });
  for (const id of ids) mixed.command(id, { kind: 'convoy', convoyId: `c${c}` });
}
let mixedPublished = 0;
const mixedTimes = timeSteps(
  () => {
    mixed.step();
    mixedPublished += mixed.takeDue().length;
  },
  200,
  50,
);
const mixedPerStep = mixedPublished / 250;
const agentsPerMs = MIXED_N / mixedTimes.wall;
console.log(
  `AgentHost step + takeDue, ${MIXED_N.toLocaleString('en')} mixed agents (VTOL / quadrotor; hold, waypoints, velocity, take-off, 20 convoys of 100): ${mixedTimes.wall.toFixed(2)} ms/step median (cpu ${mixedTimes.cpu.toFixed(2)}), ${agentsPerMs.toFixed(0)} agents/ms (cpu ${(MIXED_N / mixedTimes.cpu).toFixed(0)}), ${mixedPerStep.toFixed(0)} states published per step`,
);

mkdirSync('bench/results', { recursive: true });
writeFileSync('bench/results/sim-step.json', `${JSON.stringify({ dt: DT, convoy: rows, swarm100LinksMs: linkedMs.wall, swarm100SharedMs: sharedMs.wall, agentHost1000Ms: hostMs, agentHostConvoy200Ms: convoyHostMs, agentHostMixed10k: { n: MIXED_N, stepMs: mixedTimes.wall, stepCpuMs: mixedTimes.cpu, agentsPerMs, statesPerStep: mixedPerStep } }, null, 2)}\n`);
