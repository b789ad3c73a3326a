// The convoy step at scale: today's ConvoySwarm (neighbour list with a skin, slot records) next to
// the previous one (a cell list rebuilt every step, bench/lib/convoy-swarm-previous.ts), same
// agents, interleaved step by step in one process so both see the same machine load. Prints the
// median ms per step (wall, and CPU of this process), the ratio previous / today, and the largest
// difference of the two trajectories (the same maths: rounding only). Then AgentHost with the full
// vehicle models at 10,000 mixed agents (air taxis and quadrotors): step and takeDue.
// Run: npm run bench -- convoy-step
import { mkdirSync, writeFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { AgentHost, ConvoySwarm, DEFAULT_CONVOY_PARAMS, Rng } from '@cam/sim';
import { PreviousConvoySwarm } from './lib/convoy-swarm-previous';
import { median } from './lib/stats';

const DT = 0.02;

interface Swarm {
  n: number;
  pos: Float64Array;
  vel: Float64Array;
  step(dt: number): void;
}

/** A convoy on a jittered grid at the desired spacing (about 26 neighbours within sigma each), flying east. */
function layOut(s: Swarm): void {
  const spacing = DEFAULT_CONVOY_PARAMS.spacing;
  const rng = new Rng(s.n);
  const side = Math.ceil(Math.sqrt(s.n));
  for (let i = 0; i < s.n; i++) {
    s.pos[3 * i] = (i % side) * spacing + rng.range(-10, 10);
    s.pos[3 * i + 1] = Math.floor(i / side) * spacing + rng.range(-10, 10);
    s.pos[3 * i + 2] = 150 + rng.range(-5, 5);
    s.vel[3 * i] = 30 + rng.range(-3, 3);
    s.vel[3 * i + 1] = rng.range(-3, 3);
  }
}

const cpuMs = (): number => {
  const c = process.cpuUsage();
  return (c.user + c.system) / 1e3;
};

/** One step, timed: [wall ms, CPU ms]. */
function timed(s: Swarm): [number, number] {
  const c0 = cpuMs();
  const t0 = process.hrtime.bigint();
  s.step(DT);
  return [Number(process.hrtime.bigint() - t0) / 1e6, cpuMs() - c0];
}

interface Row {
  n: number;
  steps: number;
  todayMs: number;
  todayCpuMs: number;
  previousMs: number;
  previousCpuMs: number;
  ratio: number;
  ratioCpu: number;
  listBuilds: number;
  listedPairs: number;
  worstDifference: number;
}

function compare(n: number, steps: number): Row {
  const options = { n, params: { ...DEFAULT_CONVOY_PARAMS }, route: [[0, 0, 150], [1e6, 0, 150]] as [number, number, number][], speed: 40, maxAccel: 3, maxSpeed: 60 };
  const today = new ConvoySwarm(options);
  const previous = new PreviousConvoySwarm(options);
  layOut(today);
  layOut(previous);
  const warmup = 30;
  const wall: [number[], number[]] = [[], []];
  const cpu: [number[], number[]] = [[], []];
  for (let t = 0; t < warmup + steps; t++) {
    // alternate who goes first, so neither always runs on the other's warm caches
    const order = t % 2 === 0 ? [0, 1] : [1, 0];
    for (const w of order) {
      const [ms, c] = timed(w === 0 ? today : previous);
      if (t >= warmup) {
        wall[w].push(ms);
        cpu[w].push(c);
      }
    }
  }
  let worst = 0;
  for (let k = 0; k < 3 * n; k++) worst = Math.max(worst, Math.abs(today.pos[k] - previous.pos[k]), Math.abs(today.vel[k] - previous.vel[k]));
  const [todayMs, previousMs] = [median(wall[0]), median(wall[1])];
  const [todayCpuMs, previousCpuMs] = [median(cpu[0]), median(cpu[1])];
  return { n, steps, todayMs, todayCpuMs, previousMs, previousCpuMs, ratio: previousMs / todayMs, ratioCpu: previousCpuMs / todayCpuMs, listBuilds: today.listBuilds, listedPairs: today.listedPairs, worstDifference: worst };
}

const load0 = loadavg()[0];
const rows = [compare(1_000, 400), compare(10_000, 200)];
console.log(`ConvoySwarm step, today (neighbour list) vs previous (cell list every step), interleaved, ${DT} s steps; load average ${load0.toFixed(1)} -> ${loadavg()[0].toFixed(1)} on ${cpus().length} CPUs`);
console.log('       N  steps  today ms/step  (cpu ms)  previous ms/step  (cpu ms)  previous/today  (cpu)  list builds  listed pairs  max |difference|');
for (const r of rows) {
  console.log(
    `${String(r.n).padStart(8)}  ${String(r.steps).padStart(5)}  ${r.todayMs.toFixed(3).padStart(13)}  ${r.todayCpuMs.toFixed(3).padStart(8)}  ${r.previousMs.toFixed(3).padStart(16)}  ${r.previousCpuMs.toFixed(3).padStart(8)}  ${r.ratio.toFixed(2).padStart(14)}  ${r.ratioCpu.toFixed(2).padStart(5)}  ${String(r.listBuilds).padStart(11)}  ${String(r.listedPairs).padStart(12)}  ${r.worstDifference.toExponential(1).padStart(16)}`,
  );
}

// AgentHost with the full vehicle models: 10,000 agents, half VTOL air taxis, half quadrotors, a
// third each holding, flying a waypoint loop, flying a velocity; publication at 10 Hz (takeDue).
const host = new AgentHost();
const rng = new Rng(3);
const HOST_N = 10_000;
for (let i = 0; i < HOST_N; i++) {
  const id = `a${i}`;
  host.spawn({ id, type: i % 2 ? 'vtol' : 'quadrotor', position: [rng.range(-20_000, 20_000), rng.range(-20_000, 20_000), rng.range(50, 300)] });
  if (i % 3 === 1) host.command(id, { kind: 'waypoints', waypoints: [[rng.range(-20_000, 20_000), rng.range(-20_000, 20_000), 200], [0, 0, 150]], loop: true });
  if (i % 3 === 2) host.command(id, { kind: 'velocity', velocity: [rng.range(-10, 10), rng.range(-10, 10), 0] });
}
const stepWall: number[] = [];
const stepCpu: number[] = [];
const dueWall: number[] = [];
let published = 0;
for (let t = 0; t < 30 + 200; t++) {
  const c0 = cpuMs();
  const t0 = process.hrtime.bigint();
  host.step();
  const t1 = process.hrtime.bigint();
  const c1 = cpuMs();
  const due = host.takeDue();
  const t2 = process.hrtime.bigint();
  if (t >= 30) {
    stepWall.push(Number(t1 - t0) / 1e6);
    stepCpu.push(c1 - c0);
    dueWall.push(Number(t2 - t1) / 1e6);
    published += due.length;
  }
}
const hostStepMs = median(stepWall);
const hostStepCpuMs = median(stepCpu);
const hostTakeDueMs = median(dueWall);
console.log(
  `AgentHost, ${HOST_N.toLocaleString('en')} agents (VTOL and quadrotor; hold / waypoints / velocity): step ${hostStepMs.toFixed(3)} ms median (cpu ${hostStepCpuMs.toFixed(3)}, ${((hostStepMs * 1000) / HOST_N).toFixed(2)} us/agent); takeDue ${hostTakeDueMs.toFixed(3)} ms (${(published / 200).toFixed(0)} states per step)`,
);

mkdirSync('bench/results', { recursive: true });
writeFileSync('bench/results/convoy-step.json', `${JSON.stringify({ dt: DT, loadAverage: load0, convoy: rows, agentHost: { n: HOST_N, stepMs: hostStepMs, stepCpuMs: hostStepCpuMs, takeDueMs: hostTakeDueMs } }, null, 2)}\n`);
