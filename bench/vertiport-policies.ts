// The two slot-scheduling policies side by side on scenarios/vertiport-network.json (20 air taxis, three
// vertiports, 30 simulated minutes), the same seeded demand for both, over several seeds: slot delay (mean,
// p95, max), holding, longest queue, landings, pad conflicts. FCFS is the baseline measured in the same run;
// the ratio is rolling horizon over FCFS, per seed and for the medians.
// Run: npm run bench -- vertiport-policies [--seeds 1..5]
import { fileURLToPath } from 'node:url';
import { loadScenario, runScenario, type VertiportRunFigures } from '@cam/services';

const arg = process.argv.indexOf('--seeds');
const [from, to] = (arg > 0 ? process.argv[arg + 1] : '1..5').split('..').map(Number);
const seeds = Array.from({ length: to - from + 1 }, (_, i) => from + i);
const scenario = await loadScenario(fileURLToPath(new URL('../scenarios/vertiport-network.json', import.meta.url)));

const median = (xs: number[]): number => {
  const s = [...xs].sort((a, b) => a - b);
  const m = Math.floor(s.length / 2);
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};
const run = (seed: number, policy: 'fcfs' | 'rolling-horizon'): VertiportRunFigures =>
  runScenario({ ...scenario, seed, vertiports: { ...scenario.vertiports!, policy } }).report.vertiports!;

type Row = { seed: number; fcfs: VertiportRunFigures; rh: VertiportRunFigures };
const rows: Row[] = seeds.map((seed) => ({ seed, fcfs: run(seed, 'fcfs'), rh: run(seed, 'rolling-horizon') }));

const metrics: [string, (f: VertiportRunFigures) => number][] = [
  ['slot delay mean (s)', (f) => f.totals.slotDelay.mean],
  ['slot delay p95 (s)', (f) => f.totals.slotDelay.p95],
  ['slot delay max (s)', (f) => f.totals.slotDelay.max],
  ['holding mean (s)', (f) => f.totals.holding.mean],
  ['longest queue', (f) => f.totals.longestQueue],
  ['landings', (f) => f.totals.landings],
  ['departures', (f) => f.totals.departures],
  ['pad conflicts', (f) => f.totals.padConflicts],
];
const fmt = (x: number) => (Number.isInteger(x) ? String(x) : x.toFixed(2));
const ratio = (a: number, b: number) => (b === 0 ? (a === 0 ? '1.00' : 'inf') : (a / b).toFixed(2));

console.log(`vertiport-network, ${scenario.vertiports!.fleet!.taxis} taxis, ${scenario.duration} s, seeds ${from}..${to}`);
console.log(['metric', ...seeds.map((s) => `seed ${s} fcfs / rh`), 'median fcfs', 'median rh', 'ratio rh/fcfs'].join(' | '));
for (const [name, get] of metrics) {
  const f = rows.map((r) => get(r.fcfs));
  const h = rows.map((r) => get(r.rh));
  console.log([name, ...rows.map((_, i) => `${fmt(f[i])} / ${fmt(h[i])}`), fmt(median(f)), fmt(median(h)), ratio(median(h), median(f))].join(' | '));
}
console.log('\nper vertiport, median over seeds (fcfs / rh): slot delay mean, p95, max; utilisation; longest queue');
for (const id of rows[0].fcfs.vertiports.map((v) => v.id)) {
  const pick = (f: VertiportRunFigures) => f.vertiports.find((v) => v.id === id)!;
  const m = (get: (v: VertiportRunFigures['vertiports'][number]) => number) => `${fmt(median(rows.map((r) => get(pick(r.fcfs)))))} / ${fmt(median(rows.map((r) => get(pick(r.rh)))))}`;
  console.log(`${id}: delay mean ${m((v) => v.slotDelay.mean)}, p95 ${m((v) => v.slotDelay.p95)}, max ${m((v) => v.slotDelay.max)}; utilisation ${m((v) => v.padUtilisation)}; queue ${m((v) => v.longestQueue)}`);
}
