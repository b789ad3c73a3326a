// Headless speed of the Oracle Park demo: simulated seconds per wall second, for the demo as shipped and with
// 100 and 1,000 extra agents in traffic around it. Medians of several runs; the ratio is against the plain
// demo measured in the same run. Run: node --import tsx bench/scenario-speed.ts [--runs N]
import { mkdirSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { loadScenario, runScenario, type Scenario } from '@cam/services';

const runsArg = process.argv.indexOf('--runs');
const runs = runsArg > 0 ? Math.max(1, Number(process.argv[runsArg + 1])) : 5;
const demoPath = fileURLToPath(new URL('../scenarios/oracle-park-sar.json', import.meta.url));
const demo = await loadScenario(demoPath);

const median = (xs: number[]): number => {
  const s = [...xs].sort((a, b) => a - b);
  const m = Math.floor(s.length / 2);
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

function withTraffic(base: Scenario, count: number): Scenario {
  if (count === 0) return base;
  // Quadrotors looping between random points within 4 km, below the convoy's 300 m.
  return { ...base, traffic: { count, type: 'quadrotor', radius: 4_000, center: [0, 0, 0], altitude: [100, 250], waypoints: 4 } };
}

interface Row {
  extra: number;
  agents: number;
  medianWall: number;
  speedup: number;
  ratio: number;
  intrusions: number;
  minSeparation: number;
}

const rows: Row[] = [];
let baseline = 0;
for (const extra of [0, 100, 1_000]) {
  const scenario = withTraffic(demo, extra);
  const n = extra >= 1_000 ? Math.max(1, Math.ceil(runs / 2)) : runs;
  runScenario(scenario); // warm-up: JIT and caches, not measured
  const walls: number[] = [];
  let last: ReturnType<typeof runScenario> | null = null;
  for (let i = 0; i < n; i++) {
    last = runScenario(scenario);
    walls.push(last.wallSeconds);
  }
  const wall = median(walls);
  const speedup = scenario.duration / wall;
  if (extra === 0) baseline = speedup;
  rows.push({
    extra,
    agents: last!.report.agents,
    medianWall: wall,
    speedup,
    ratio: speedup / baseline,
    intrusions: last!.report.intrusions.count,
    minSeparation: last!.report.separation.min.value,
  });
  process.stderr.write(`  ${extra} extra agents: ${n} runs, median ${wall.toFixed(3)} s wall\n`);
}

console.log(`scenario-speed: "${demo.name}", ${demo.duration} s simulated at dt ${demo.dt} s, median of ${runs} runs (${Math.ceil(runs / 2)} for 1,000 extra)`);
console.log('extra agents | agents | median wall s | x real time | ratio vs demo | intrusions (traffic) | min separation m');
for (const r of rows) {
  console.log(
    `${String(r.extra).padStart(12)} | ${String(r.agents).padStart(6)} | ${r.medianWall.toFixed(3).padStart(13)} | ${r.speedup.toFixed(1).padStart(11)} | ${r.ratio.toFixed(3).padStart(13)} | ${String(r.intrusions).padStart(20)} | ${r.minSeparation.toFixed(1).padStart(16)}`,
  );
}
const out = fileURLToPath(new URL('./results/', import.meta.url));
mkdirSync(out, { recursive: true });
writeFileSync(`${out}scenario-speed.json`, `${JSON.stringify({ scenario: demo.name, duration: demo.duration, runs, rows }, null, 2)}\n`);
