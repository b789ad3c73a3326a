// The convoy step at scale: variants of ConvoySwarm on the same agents, interleaved step by step in
// one process so that all see the same machine load (the machine is shared: read the ratios, not
// the milliseconds). The reference, `list`, is the step as it was before the lanes and the smaller
// default skin (neighbour list with a skin of 12.5 m = sigma / 20, slot records, one lane: the same
// code as ConvoySwarm with `skin: 12.5`, bit for bit); next to it: the step before the neighbour list
// (`previous`, a cell list rebuilt every step, bench/lib/convoy-swarm-previous.ts), other skins
// (6.25 m = sigma / 40 is today's default), the sweep cut into lanes in one thread, and
// ThreadedConvoySwarm (lanes on worker threads: 8 lanes at skins 6.25 m and 12.5 m, 16 lanes). The
// `list` variant runs today's code (its sweep and validity test got faster with it); `previous`
// is a fixed reference. Prints per variant the
// median and the mean ms per step (the mean carries the list rebuilds), the median CPU ms of the
// process (every thread), list / variant (above 1: the variant is faster), builds, and the largest
// difference from `list` (rounding), whether the threads gave the one-thread numbers bit for bit, and before
// and after, how much a second busy thread gets from the machine at that moment. Then what 200 steps
// of `list` allocate (GC events, heap growth), and AgentHost with the full
// vehicle models at 10,000 mixed agents (air taxis and quadrotors): step and takeDue.
// Run: npm run bench -- convoy-step
import { PerformanceObserver } from 'node:perf_hooks';
import { mkdirSync, writeFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { Worker } from 'node:worker_threads';
import { AgentHost, ConvoySwarm, type ConvoySwarmOptions, DEFAULT_CONVOY_PARAMS, Rng } from '@cam/sim';
import { ThreadedConvoySwarm } from '@cam/sim/threads';
import { PreviousConvoySwarm } from './lib/convoy-swarm-previous';
import { ConvoySwarm as ConvoySwarmBefore } from './lib/convoy-step-before/convoySwarm';
import { ThreadedConvoySwarm as ThreadedBefore } from './lib/convoy-step-before/convoyThreads';
import { median } from './lib/stats';

const DT = 0.02;
const WARMUP = 30;

interface Swarm {
  n: number;
  pos: Float64Array;
  vel: Float64Array;
  step(dt: number): void;
  readonly listBuilds?: number;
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

const options = (n: number): ConvoySwarmOptions => ({ n, params: { ...DEFAULT_CONVOY_PARAMS }, route: [[0, 0, 150], [1e6, 0, 150]], speed: 40, maxAccel: 3, maxSpeed: 60 });

interface Variant {
  name: string;
  make(n: number): Swarm;
}

const LIST: Variant = { name: 'list (skin 12.5 m, 1 lane)', make: (n) => new ConvoySwarm({ ...options(n), skin: 12.5 }) };
const VARIANTS: Variant[] = [
  LIST,
  { name: 'previous (cell list every step)', make: (n) => new PreviousConvoySwarm(options(n)) },
  { name: 'skin 3 m', make: (n) => new ConvoySwarm({ ...options(n), skin: 3 }) },
  { name: 'skin 6.25 m (the default)', make: (n) => new ConvoySwarm(options(n)) },
  { name: 'skin 25 m', make: (n) => new ConvoySwarm({ ...options(n), skin: 25 }) },
  { name: '8 lanes, one thread, skin 6.25 m', make: (n) => new ConvoySwarm({ ...options(n), lanes: 8 }) },
  { name: 'before: one thread, skin 6.25 m', make: (n) => new ConvoySwarmBefore(options(n)) },
  { name: 'before: threads, 1 worker, 8 lanes', make: (n) => new ThreadedBefore({ ...options(n), workers: 1 }) },
  { name: 'threads: 1 worker, 16 lanes, 6.25 m', make: (n) => new ThreadedConvoySwarm({ ...options(n), workers: 1, lanes: 16 }) },
  { name: 'threads: 1 worker, 8 lanes, 12.5 m', make: (n) => new ThreadedConvoySwarm({ ...options(n), workers: 1, skin: 12.5 }) },
  { name: 'threads: 1 worker, 8 lanes, 6.25 m', make: (n) => new ThreadedConvoySwarm({ ...options(n), workers: 1 }) },
];
const THREADS = VARIANTS[VARIANTS.length - 1];

interface Row {
  n: number;
  variant: string;
  steps: number;
  medianMs: number;
  meanMs: number;
  cpuMs: number;
  ratio: number;
  builds: number;
  worstDifference: number;
  /** ThreadedConvoySwarm: the share of lanes its worker ran. */
  workerShare?: number;
}

function compare(n: number, steps: number, variants: Variant[]): Row[] {
  const swarms = variants.map((v) => v.make(n));
  for (const s of swarms) layOut(s);
  const wall: number[][] = swarms.map(() => []);
  const cpu: number[][] = swarms.map(() => []);
  for (let t = 0; t < WARMUP + steps; t++) {
    // rotate who goes first, so no variant always runs on another's warm caches
    for (let k = 0; k < swarms.length; k++) {
      const w = (k + t) % swarms.length;
      const c0 = cpuMs();
      const t0 = process.hrtime.bigint();
      swarms[w].step(DT);
      const ms = Number(process.hrtime.bigint() - t0) / 1e6;
      if (t >= WARMUP) {
        wall[w].push(ms);
        cpu[w].push(cpuMs() - c0);
      }
    }
  }
  const reference = swarms[0];
  const listMedian = median(wall[0]);
  const rows = swarms.map((s, w): Row => {
    let worst = 0;
    for (let k = 0; k < 3 * n; k++) worst = Math.max(worst, Math.abs(s.pos[k] - reference.pos[k]), Math.abs(s.vel[k] - reference.vel[k]));
    const medianMs = median(wall[w]);
    const workerShare = s instanceof ThreadedConvoySwarm ? s.workerShare : s instanceof ThreadedBefore ? s.lanesByWorkers / (2 * s.laneCount * (WARMUP + steps)) : undefined;
    return { n, variant: variants[w].name, steps, medianMs, meanMs: wall[w].reduce((a, b) => a + b, 0) / steps, cpuMs: median(cpu[w]), ratio: listMedian / medianMs, builds: s.listBuilds ?? WARMUP + steps, worstDifference: worst, workerShare };
  });
  // the same lanes in one thread and on threads must give the same numbers bit for bit
  for (const t of swarms) {
    if (!(t instanceof ThreadedConvoySwarm)) continue;
    const one = swarms.find((s) => s instanceof ConvoySwarm && !(s instanceof ThreadedConvoySwarm) && s.laneCount === t.laneCount && s.options.skin === t.options.skin);
    if (!one) continue;
    let differing = 0;
    for (let k = 0; k < 3 * n; k++) if (!Object.is(one.pos[k], t.pos[k]) || !Object.is(one.vel[k], t.vel[k])) differing++;
    console.log(`N = ${n}: ${t.laneCount} lanes on threads vs in one thread: ${differing} of ${6 * n} values differ`);
  }
  // and today's one-thread step gives what the step before the parallel rebuild gave, bit for bit
  const before = swarms.find((s) => s instanceof ConvoySwarmBefore && !(s instanceof ThreadedBefore));
  const today = swarms.find((s) => s instanceof ConvoySwarm && !(s instanceof ThreadedConvoySwarm) && s.laneCount === 1 && s.options.skin === undefined);
  if (before && today) {
    let differing = 0;
    for (let k = 0; k < 3 * n; k++) if (!Object.is(before.pos[k], today.pos[k]) || !Object.is(before.vel[k], today.vel[k])) differing++;
    console.log(`N = ${n}: one thread, current vs before the parallel rebuild: ${differing} of ${6 * n} values differ`);
  }
  for (const s of swarms) if (s instanceof ThreadedConvoySwarm || s instanceof ThreadedBefore) void s.close();
  return rows;
}

/**
 * Allocation by `list` at N = 10,000 over 200 steps after its warm-up: GC events, and the growth of
 * the heap (bytes per step; meaningful when no GC ran). 0 and about 0: a step allocates nothing.
 */
async function allocationDuringSteps(): Promise<{ gcEvents: number; bytesPerStep: number }> {
  const s = LIST.make(10_000);
  layOut(s);
  for (let t = 0; t < WARMUP; t++) s.step(DT);
  let gcEvents = 0;
  const observer = new PerformanceObserver((list) => {
    gcEvents += list.getEntries().length;
  });
  observer.observe({ entryTypes: ['gc'] });
  const heap0 = process.memoryUsage().heapUsed;
  for (let t = 0; t < 200; t++) s.step(DT);
  const heap1 = process.memoryUsage().heapUsed;
  await new Promise((resolve) => setTimeout(resolve, 50)); // entries are delivered asynchronously
  observer.disconnect();
  return { gcEvents, bytesPerStep: (heap1 - heap0) / 200 };
}

/**
 * What a second thread gets from the machine right now: one busy loop alone, then the same loop on
 * this thread and on a worker at once; 2 x alone / together (2: a free core, 1: none).
 */
async function parallelismProbe(): Promise<number> {
  const loop = 'let x = 0; for (let i = 0; i < 1e8; i++) x += i * 1e-9; return x;';
  const spin = new Function(loop) as () => number;
  spin();
  let t0 = performance.now();
  spin();
  const alone = performance.now() - t0;
  const worker = new Worker(`const { parentPort } = require('node:worker_threads'); const spin = new Function(${JSON.stringify(loop)}); spin(); parentPort.once('message', () => parentPort.postMessage(spin()));`, { eval: true });
  await new Promise((resolve) => worker.once('online', resolve));
  const answered = new Promise((resolve) => worker.once('message', resolve));
  t0 = performance.now();
  worker.postMessage('go');
  spin();
  await answered;
  const together = performance.now() - t0;
  await worker.terminate();
  return (2 * alone) / together;
}

const load0 = loadavg()[0];
const probeBefore = await parallelismProbe();
const rows = [...compare(1_000, 400, [LIST, VARIANTS[1], VARIANTS[3], THREADS]), ...compare(10_000, 200, VARIANTS)];
const probeAfter = await parallelismProbe();
console.log(`ConvoySwarm step variants, interleaved, ${DT} s steps; load average ${load0.toFixed(1)} -> ${loadavg()[0].toFixed(1)} on ${cpus().length} CPUs; two busy threads ran ${probeBefore.toFixed(2)} x / ${probeAfter.toFixed(2)} x as fast as one (before / after)`);
console.log('       N  variant                               median ms  mean ms  cpu ms (all threads)  list/variant  builds  max |difference| from list');
for (const r of rows) {
  console.log(
    `${String(r.n).padStart(8)}  ${r.variant.padEnd(36)}  ${r.medianMs.toFixed(3).padStart(9)}  ${r.meanMs.toFixed(3).padStart(7)}  ${r.cpuMs.toFixed(3).padStart(20)}  ${r.ratio.toFixed(2).padStart(12)}  ${String(r.builds).padStart(6)}  ${r.worstDifference.toExponential(1).padStart(26)}${r.workerShare === undefined ? '' : `  (worker ran ${(100 * r.workerShare).toFixed(0)} % of the lane tasks)`}`,
  );
}
const allocation = await allocationDuringSteps();
console.log(`list at N = 10,000, 200 steps: ${allocation.gcEvents} GC events, heap growth ${allocation.bytesPerStep.toFixed(0)} bytes per step`);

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
writeFileSync('bench/results/convoy-step.json', `${JSON.stringify({ dt: DT, loadAverage: load0, convoy: rows, parallelism: [probeBefore, probeAfter], allocation, agentHost: { n: HOST_N, stepMs: hostStepMs, stepCpuMs: hostStepCpuMs, takeDueMs: hostTakeDueMs } }, null, 2)}\n`);
