// Conflict detection per tick: the state-based detector over a cell list (cell = what the lookahead
// can close) next to the same maths over all pairs, in the same run, for 1,000, 5,000 and 10,000
// agents at a constant density (one per 150 m x 150 m, heights 60-180 m, random headings up to
// 16 m/s). Prints medians (wall and CPU of this process), the ratio all-pairs / cell list, and checks
// both found the same conflicts.
// Run: npm run bench -- conflicts
import { mkdirSync, writeFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { ConflictDetector, type ConflictParams, detectConflictsAllPairs, Rng } from '@cam/sim';
import { median } from './lib/stats';

const PARAMS: ConflictParams = { rpz: 50, hpz: 15, lookahead: 20 };
const SPACING = 150;

function traffic(n: number): { pos: Float64Array; vel: Float64Array } {
  const rng = new Rng(n);
  const side = Math.sqrt(n) * SPACING;
  const pos = new Float64Array(3 * n);
  const vel = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    pos[3 * i] = rng.range(-side / 2, side / 2);
    pos[3 * i + 1] = rng.range(-side / 2, side / 2);
    pos[3 * i + 2] = rng.range(60, 180);
    const heading = rng.range(0, 2 * Math.PI);
    const speed = rng.range(0, 16);
    vel[3 * i] = speed * Math.cos(heading);
    vel[3 * i + 1] = speed * Math.sin(heading);
    vel[3 * i + 2] = rng.next() < 0.2 ? rng.range(-3, 5) : 0;
  }
  return { pos, vel };
}

/** Moves every agent one 0.1 s tick along its velocity, so each call sees a fresh state. */
function advance(pos: Float64Array, vel: Float64Array): void {
  for (let i = 0; i < pos.length; i++) pos[i] += 0.1 * vel[i];
}

function time(run: () => void, iterations: number, warmup: number): { wall: number; cpu: number } {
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

const plan = [
  { n: 1_000, iters: 60, naiveIters: 15 },
  { n: 5_000, iters: 30, naiveIters: 5 },
  { n: 10_000, iters: 20, naiveIters: 3 },
];

const rows = [];
for (const { n, iters, naiveIters } of plan) {
  const { pos, vel } = traffic(n);
  const detector = new ConflictDetector(PARAMS);
  const first = detector.detect(pos, vel, n);
  const ref = detectConflictsAllPairs(pos, vel, n, PARAMS);
  const same = JSON.stringify(first.conflicts) === JSON.stringify(ref.conflicts) && JSON.stringify(first.losses) === JSON.stringify(ref.losses);
  const cell = time(() => {
    advance(pos, vel);
    detector.detect(pos, vel, n);
  }, iters, 5);
  const naive = time(() => {
    advance(pos, vel);
    detectConflictsAllPairs(pos, vel, n, PARAMS);
  }, naiveIters, 1);
  rows.push({
    n,
    conflicts: first.conflicts.length,
    losses: first.losses.length,
    candidatesPerAgent: first.candidates / n,
    same,
    cellMs: cell.wall,
    cellCpuMs: cell.cpu,
    allPairsMs: naive.wall,
    allPairsCpuMs: naive.cpu,
    ratio: naive.wall / cell.wall,
  });
}

console.log(`conflict detection per tick (rpz ${PARAMS.rpz} m, hpz ${PARAMS.hpz} m, lookahead ${PARAMS.lookahead} s), medians; load average ${loadavg()[0].toFixed(1)} on ${cpus().length} CPUs`);
console.log('       N  conflicts  losses  pairs/agent  cell ms/tick  (cpu ms)  all-pairs ms/tick  (cpu ms)  all/cell  same  cell us/agent');
for (const r of rows) {
  console.log(
    `${String(r.n).padStart(8)}  ${String(r.conflicts).padStart(9)}  ${String(r.losses).padStart(6)}  ${r.candidatesPerAgent.toFixed(1).padStart(11)}  ${r.cellMs.toFixed(3).padStart(12)}  ${r.cellCpuMs.toFixed(2).padStart(8)}  ${r.allPairsMs.toFixed(2).padStart(17)}  ${r.allPairsCpuMs.toFixed(2).padStart(8)}  ${r.ratio.toFixed(1).padStart(8)}  ${r.same ? 'yes' : 'NO'}  ${((r.cellMs * 1000) / r.n).toFixed(3).padStart(13)}`,
  );
}
mkdirSync('bench/results', { recursive: true });
writeFileSync('bench/results/conflicts.json', `${JSON.stringify({ params: PARAMS, spacing: SPACING, rows }, null, 2)}\n`);
if (rows.some((r) => !r.same)) process.exitCode = 1;
