import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { parseArgs } from 'node:util';
import type { ConvoyComms } from '@cam/protocol';
import { Rng } from '@cam/sim';
import { loadScenario } from '../../scenario/load';
import type { Scenario } from '../../scenario/schema';
import { runScenario } from '../inprocess';
import { linePlot, type PlotSeries } from '../svgPlot';

// The convoy-communication study (docs/studies/convoy-comms.md): the Oracle Park convoy under
// coupling 'sum' and 'mean', link delays and independent losses, several seeds each; then, on a
// smaller grid, Gilbert-Elliott bursts at the same mean losses, a communication range below sigma,
// and jittered delays. A seed moves every convoy member's start by up to 15 metres (east and north)
// and seeds the links. Every link carries at most `rate` states per second (default 10 Hz, what an
// AgentHost publishes); a perfect-link run per coupling and seed is the reference.
// Writes results.json and one SVG per metric; prints a Markdown table.
//
//   node --import tsx packages/services/src/runner/studies/convoyComms.ts [--seeds 4] [--rate 10] [--out docs/studies/convoy-comms]

export const DELAYS = [0, 0.2, 0.5, 1, 1.5, 2, 3];
export const LOSSES = [0, 0.1, 0.3];
export const COUPLINGS = ['mean', 'sum'] as const;
/** Mean burst lengths (states) of the Gilbert-Elliott cases, at the mean losses LOSSES (1: independent). */
export const BURSTS = [5, 20];
export const BURST_DELAYS = [0, 1];
/** Communication ranges below sigma (250 m), metres. */
export const RANGES = [200, 150, 100, 60];
export const RANGE_DELAYS = [0, 0.5];
/** Jitter (uniform in [0, jitter] s, no base delay): mean delays 0.25, 0.5 and 1 s. */
export const JITTERS = [0.5, 1, 2];

export interface StudyCase {
  coupling: (typeof COUPLINGS)[number];
  delay: number;
  loss: number;
  /** States per second per link; 0: every step. Null: perfect links (no model at all). */
  rate: number | null;
  /** The receiver extrapolates each state by its age (default false: used as sent). */
  predict?: boolean;
  /** Losses in Gilbert-Elliott bursts of this mean length (states), at the same mean loss (default: independent). */
  burst?: number;
  /** Communication range, metres (default: none). */
  range?: number;
  /** Jitter added to `delay`, uniform in [0, jitter] seconds (default 0). */
  jitter?: number;
}

/** Whether two cases are the same (seeds aside). */
export function sameCase(a: StudyCase, b: StudyCase): boolean {
  return (
    a.coupling === b.coupling &&
    a.delay === b.delay &&
    a.loss === b.loss &&
    a.rate === b.rate &&
    (a.predict ?? false) === (b.predict ?? false) &&
    (a.burst ?? 1) === (b.burst ?? 1) &&
    (a.range ?? Infinity) === (b.range ?? Infinity) &&
    (a.jitter ?? 0) === (b.jitter ?? 0)
  );
}

/**
 * Gilbert-Elliott p and r (every state lost in the bad state, none in the good) for a mean loss and
 * a mean burst length: bursts last 1 / r states, the chain is bad p / (p + r) of the time.
 */
export function burstLoss(loss: number, burst: number): { kind: 'gilbert-elliott'; p: number; r: number } {
  const r = 1 / burst;
  return { kind: 'gilbert-elliott', p: (loss * r) / (1 - loss), r };
}

/** The links of one case (undefined: perfect links, no model). */
export function caseComms(c: StudyCase): ConvoyComms | undefined {
  if (c.rate === null) return undefined;
  const loss = c.loss > 0 ? (c.burst !== undefined && c.burst > 1 ? burstLoss(c.loss, c.burst) : { kind: 'independent' as const, p: c.loss }) : undefined;
  return {
    ...(c.predict ? { predict: true } : {}),
    ...(c.rate > 0 ? { rate: c.rate } : {}),
    ...(c.delay > 0 ? { delay: c.delay } : {}),
    ...(c.jitter ? { jitter: c.jitter } : {}),
    ...(c.range !== undefined ? { range: c.range } : {}),
    ...(loss ? { loss } : {}),
  };
}

export interface StudyRun extends StudyCase {
  seed: number;
  minSeparation: number;
  cohesionMean: number;
  cohesionMax: number;
  polarisationMean: number;
  polarisationMin: number;
  arrived: boolean;
  deliveredFraction: number | null;
  meanAge: number | null;
}

/** The base scenario for one case and seed: convoy starts jittered, coupling and links set. */
export function studyScenario(base: Scenario, c: StudyCase, seed: number, jitter = 15): Scenario {
  const rng = new Rng(seed);
  const members = new Set(base.convoys.flatMap((cv) => cv.members));
  const agents = base.agents.map((a) => {
    if (!members.has(a.id) || !Array.isArray(a.position)) return a;
    const [x, y, z] = a.position;
    return { ...a, position: [x + rng.range(-jitter, jitter), y + rng.range(-jitter, jitter), z] as [number, number, number] };
  });
  const comms = caseComms(c);
  return {
    ...base,
    seed,
    agents,
    comms,
    convoys: base.convoys.map((cv) => ({ ...cv, params: { ...cv.params, coupling: c.coupling } })),
  };
}

export function runCase(base: Scenario, c: StudyCase, seed: number): StudyRun {
  const { report } = runScenario(studyScenario(base, c, seed));
  const cv = report.convoys[0];
  return {
    ...c,
    seed,
    minSeparation: cv.minSeparation?.value ?? NaN,
    cohesionMean: cv.cohesion?.mean ?? NaN,
    cohesionMax: cv.cohesion?.max ?? NaN,
    polarisationMean: cv.polarisation?.mean ?? NaN,
    polarisationMin: cv.polarisation?.min ?? NaN,
    arrived: cv.route.arrivedAt !== null,
    deliveredFraction: cv.links?.deliveredFraction ?? null,
    meanAge: cv.links?.meanAge ?? null,
  };
}

type Metric = 'minSeparation' | 'cohesionMean' | 'cohesionMax' | 'polarisationMean' | 'polarisationMin';

/** Mean over seeds, and the seeds' range, of a metric for each case. */
export function aggregate(runs: readonly StudyRun[], metric: Metric, c: StudyCase): { mean: number; low: number; high: number } {
  const vs = runs.filter((r) => sameCase(r, c)).map((r) => r[metric]);
  return { mean: vs.reduce((s, v) => s + v, 0) / vs.length, low: Math.min(...vs), high: Math.max(...vs) };
}

function plot(runs: readonly StudyRun[], rate: number, metric: Metric, title: string, yLabel: string, references: { y: number; label: string }[] = []): string {
  const series: PlotSeries[] = [];
  let index = 0;
  const colours = ['#1f77b4', '#ff7f0e', '#d62728'];
  for (const coupling of COUPLINGS) {
    LOSSES.forEach((loss, k) => {
      // a small x offset per series keeps the whiskers apart
      const shift = 0.015 * (index++ - 2.5);
      series.push({
        label: `${coupling}, loss ${Math.round(loss * 100)}%`,
        color: colours[k],
        dashed: coupling === 'sum',
        points: DELAYS.map((delay) => {
          const a = aggregate(runs, metric, { coupling, delay, loss, rate });
          return { x: delay + shift, y: a.mean, low: a.low, high: a.high };
        }),
      });
    });
  }
  return linePlot({ title, xLabel: `link delay, s (links at ${rate > 0 ? `${rate} Hz` : 'every step'}; ${new Set(runs.map((r) => r.seed)).size} seeds)`, yLabel, series, references, width: 720, height: 420 });
}

/** Closest approach with states used as sent and extrapolated by their age, loss 0 and 30%. */
function predictPlot(runs: readonly StudyRun[], rate: number, minSep: number): string {
  const series: PlotSeries[] = [];
  let index = 0;
  for (const coupling of COUPLINGS) {
    for (const predict of [false, true]) {
      for (const loss of [0, 0.3]) {
        const shift = 0.015 * (index++ - 3.5);
        series.push({
          label: `${coupling}, ${predict ? 'predicted' : 'as sent'}, loss ${Math.round(loss * 100)}%`,
          color: predict ? (loss === 0 ? '#2ca02c' : '#98df8a') : loss === 0 ? '#1f77b4' : '#d62728',
          dashed: coupling === 'sum',
          points: DELAYS.map((delay) => {
            const a = aggregate(runs, 'minSeparation', { coupling, delay, loss, rate, predict });
            return { x: delay + shift, y: a.mean, low: a.low, high: a.high };
          }),
        });
      }
    }
  }
  return linePlot({
    title: 'Closest approach: neighbour states as sent vs extrapolated by their age',
    xLabel: `link delay, s (links at ${rate > 0 ? `${rate} Hz` : 'every step'}; ${new Set(runs.map((r) => r.seed)).size} seeds)`,
    yLabel: 'minimum separation, m',
    series,
    references: [{ y: minSep, label: `minSeparation ${minSep} m` }],
    width: 800,
    height: 420,
    legendWidth: 240,
  });
}

/** One series of a plot: the cases it joins, each at its x. */
interface CaseSeries {
  label: string;
  color: string;
  dashed: boolean;
  cases: { x: number; c: StudyCase }[];
}

function casePlot(runs: readonly StudyRun[], metric: Metric, title: string, xLabel: string, yLabel: string, list: CaseSeries[], references: { y: number; label: string }[] = [], xShift = 0.015): string {
  const series: PlotSeries[] = list.map((s, k) => ({
    label: s.label,
    color: s.color,
    dashed: s.dashed,
    points: s.cases.map(({ x, c }) => {
      const a = aggregate(runs, metric, c);
      return { x: x + xShift * (k - (list.length - 1) / 2), y: a.mean, low: a.low, high: a.high };
    }),
  }));
  return linePlot({ title, xLabel, yLabel, series, references, width: 800, height: 420, legendWidth: 240 });
}

/** Independent loss (burst 1) against Gilbert-Elliott bursts of 5 and 20 states at the same mean loss. */
function burstSeries(rate: number): CaseSeries[] {
  const list: CaseSeries[] = [];
  const colours: Record<string, string> = { '0.1/0': '#1f77b4', '0.3/0': '#d62728', '0.1/1': '#2ca02c', '0.3/1': '#9467bd' };
  for (const coupling of COUPLINGS) {
    for (const delay of BURST_DELAYS) {
      for (const loss of [0.1, 0.3]) {
        list.push({
          label: `${coupling}, loss ${Math.round(loss * 100)}%, delay ${delay} s`,
          color: colours[`${loss}/${delay}`],
          dashed: coupling === 'sum',
          cases: [1, ...BURSTS].map((burst) => ({ x: burst, c: { coupling, delay, loss, rate, ...(burst > 1 ? { burst } : {}) } })),
        });
      }
    }
  }
  return list;
}

/** Range limits below sigma; the rightmost point (at sigma) is the same links without a range. */
function rangeSeries(rate: number, sigma: number): CaseSeries[] {
  const list: CaseSeries[] = [];
  for (const coupling of COUPLINGS) {
    for (const delay of RANGE_DELAYS) {
      list.push({
        label: `${coupling}, delay ${delay} s`,
        color: delay === 0 ? '#1f77b4' : '#ff7f0e',
        dashed: coupling === 'sum',
        cases: [...RANGES.map((range) => ({ x: range, c: { coupling, delay, loss: 0, rate, range } })), { x: sigma, c: { coupling, delay, loss: 0, rate } }],
      });
    }
  }
  return list;
}

/** Fixed delays against jitter of the same mean delay (uniform in [0, jitter]: mean jitter / 2). */
function jitterSeries(rate: number): CaseSeries[] {
  const list: CaseSeries[] = [];
  for (const coupling of COUPLINGS) {
    list.push({ label: `${coupling}, fixed delay`, color: '#1f77b4', dashed: coupling === 'sum', cases: [0, 0.2, 0.5, 1].map((delay) => ({ x: delay, c: { coupling, delay, loss: 0, rate } })) });
    list.push({
      label: `${coupling}, jitter (mean shown)`,
      color: '#ff7f0e',
      dashed: coupling === 'sum',
      cases: [{ x: 0, c: { coupling, delay: 0, loss: 0, rate } }, ...JITTERS.map((jitter) => ({ x: jitter / 2, c: { coupling, delay: 0, loss: 0, rate, jitter } }))],
    });
  }
  return list;
}

/** The cases of the burst, range and jitter grid (the delay-loss grid aside). */
export function extraCases(rate: number): StudyCase[] {
  const out: StudyCase[] = [];
  for (const coupling of COUPLINGS) {
    for (const delay of BURST_DELAYS) for (const loss of [0.1, 0.3]) for (const burst of BURSTS) out.push({ coupling, delay, loss, rate, burst });
    for (const delay of RANGE_DELAYS) for (const range of RANGES) out.push({ coupling, delay, loss: 0, rate, range });
    for (const jitter of JITTERS) out.push({ coupling, delay: 0, loss: 0, rate, jitter });
  }
  return out;
}

async function main(): Promise<void> {
  const { values } = parseArgs({ options: { rate: { type: 'string', default: '10' }, seeds: { type: 'string', default: '4' }, out: { type: 'string', default: 'docs/studies/convoy-comms' }, scenario: { type: 'string', default: 'scenarios/oracle-park-sar.json' } }, strict: true });
  const seeds = Number(values.seeds);
  if (!Number.isInteger(seeds) || seeds < 1 || seeds > 50) throw new Error(`--seeds must be an integer in [1, 50], got ${values.seeds}`);
  const rate = Number(values.rate);
  if (!(rate >= 0 && rate <= 1000)) throw new Error(`--rate must be in [0, 1000] Hz, got ${values.rate}`);
  const base = await loadScenario(values.scenario!);
  const runs: StudyRun[] = [];
  const t0 = performance.now();
  for (const coupling of COUPLINGS) {
    for (let s = 1; s <= seeds; s++) runs.push(runCase(base, { coupling, delay: 0, loss: 0, rate: null }, s));
    for (const delay of DELAYS) {
      for (const loss of LOSSES) {
        for (let s = 1; s <= seeds; s++) runs.push(runCase(base, { coupling, delay, loss, rate }, s));
        if (loss !== 0.1) for (let s = 1; s <= seeds; s++) runs.push(runCase(base, { coupling, delay, loss, rate, predict: true }, s));
        process.stderr.write(`${coupling} delay ${delay} loss ${loss}: done (${((performance.now() - t0) / 1000).toFixed(0)} s)\n`);
      }
    }
  }
  for (const c of extraCases(rate)) {
    for (let s = 1; s <= seeds; s++) runs.push(runCase(base, c, s));
    process.stderr.write(`${c.coupling} ${JSON.stringify(caseComms(c))}: done (${((performance.now() - t0) / 1000).toFixed(0)} s)\n`);
  }
  const out = values.out!;
  mkdirSync(out, { recursive: true });
  writeFileSync(join(out, 'results.json'), `${JSON.stringify({ scenario: base.name, seeds, rate, delays: DELAYS, losses: LOSSES, bursts: BURSTS, ranges: RANGES, jitters: JITTERS, runs }, null, 1)}\n`);
  const minSep = base.convoys[0].params?.minSeparation ?? 30;
  writeFileSync(join(out, 'min-separation.svg'), plot(runs, rate, 'minSeparation', 'Closest approach inside the convoy (mean over seeds, whiskers: range)', 'minimum separation, m', [{ y: minSep, label: `minSeparation ${minSep} m` }]));
  writeFileSync(join(out, 'cohesion.svg'), plot(runs, rate, 'cohesionMax', 'Convoy diameter, worst moment of the flight', 'largest distance between two members, m'));
  writeFileSync(join(out, 'cohesion-mean.svg'), plot(runs, rate, 'cohesionMean', 'Convoy diameter, mean over the flight', 'largest distance between two members, m'));
  writeFileSync(join(out, 'min-separation-predict.svg'), predictPlot(runs, rate, minSep));
  writeFileSync(join(out, 'polarisation.svg'), plot(runs, rate, 'polarisationMean', 'Polarisation, mean over the flight (1 = aligned)', 'polarisation'));
  writeFileSync(join(out, 'polarisation-min.svg'), plot(runs, rate, 'polarisationMin', 'Polarisation, worst moment of the flight', 'polarisation'));
  const sigma = base.convoys[0].params?.sigma ?? 250;
  const seedNote = `${new Set(runs.map((r) => r.seed)).size} seeds`;
  const minRef = [{ y: minSep, label: `minSeparation ${minSep} m` }];
  writeFileSync(join(out, 'bursts-min-separation.svg'), casePlot(runs, 'minSeparation', 'Closest approach: independent loss (1) against Gilbert-Elliott bursts, same mean loss', `mean burst length, states (1 = independent; links at ${rate} Hz; ${seedNote})`, 'minimum separation, m', burstSeries(rate), minRef, 0.12));
  writeFileSync(join(out, 'bursts-cohesion.svg'), casePlot(runs, 'cohesionMax', 'Convoy diameter, worst moment: independent loss against bursts', `mean burst length, states (1 = independent; links at ${rate} Hz; ${seedNote})`, 'largest distance between two members, m', burstSeries(rate), [], 0.12));
  writeFileSync(join(out, 'range-min-separation.svg'), casePlot(runs, 'minSeparation', 'Closest approach against the communication range', `communication range, m (${sigma} = sigma: no range limit; ${seedNote})`, 'minimum separation, m', rangeSeries(rate, sigma), minRef, 1.5));
  writeFileSync(join(out, 'range-cohesion.svg'), casePlot(runs, 'cohesionMax', 'Convoy diameter, worst moment, against the communication range', `communication range, m (${sigma} = sigma: no range limit; ${seedNote})`, 'largest distance between two members, m', rangeSeries(rate, sigma), [], 1.5));
  writeFileSync(join(out, 'jitter-min-separation.svg'), casePlot(runs, 'minSeparation', 'Closest approach: fixed delay against uniform jitter of the same mean', `mean link delay, s (links at ${rate} Hz; ${seedNote})`, 'minimum separation, m', jitterSeries(rate), minRef, 0.008));
  // the table
  const rows = ['| coupling | delay s | loss or link | min sep m (range) | diameter mean / max m | polarisation mean / min | arrived | delivered | mean age s |', '|---|---|---|---|---|---|---|---|---|'];
  const row = (c: StudyCase, name: string) => {
    const sep = aggregate(runs, 'minSeparation', c);
    const these = runs.filter((r) => sameCase(r, c));
    const f = (v: number, d = 1) => v.toFixed(d);
    const avg = (g: (r: StudyRun) => number | null) => these.reduce((acc, r) => acc + (g(r) ?? 0), 0) / these.length;
    rows.push(`| ${name} | ${f(sep.mean)} (${f(sep.low)}-${f(sep.high)}) | ${f(aggregate(runs, 'cohesionMean', c).mean, 0)} / ${f(aggregate(runs, 'cohesionMax', c).mean, 0)} | ${f(aggregate(runs, 'polarisationMean', c).mean, 4)} / ${f(aggregate(runs, 'polarisationMin', c).mean, 3)} | ${these.filter((r) => r.arrived).length}/${these.length} | ${c.rate === null ? '1' : f(avg((r) => r.deliveredFraction), 3)} | ${c.rate === null ? '0' : f(avg((r) => r.meanAge), 3)} |`);
  };
  for (const coupling of COUPLINGS) {
    row({ coupling, delay: 0, loss: 0, rate: null }, `${coupling} | perfect links | -`);
    for (const delay of DELAYS) for (const loss of LOSSES) row({ coupling, delay, loss, rate }, `${coupling} | ${delay} | ${Math.round(loss * 100)}%`);
    for (const delay of DELAYS) for (const loss of [0, 0.3]) row({ coupling, delay, loss, rate, predict: true }, `${coupling}, predicted | ${delay} | ${Math.round(loss * 100)}%`);
  }
  for (const c of extraCases(rate)) {
    const what = c.burst ? `${Math.round(c.loss * 100)}% in bursts of ${c.burst}` : c.range !== undefined ? `range ${c.range} m` : `jitter 0-${c.jitter} s`;
    row(c, `${c.coupling} | ${c.delay} | ${what}`);
  }
  console.log(rows.join('\n'));
  process.stderr.write(`${runs.length} runs in ${((performance.now() - t0) / 1000).toFixed(0)} s\n`);
}

if (process.argv[1] && import.meta.url === new URL(`file://${process.argv[1]}`).href) {
  main().catch((err: unknown) => {
    console.error((err as Error).message);
    process.exit(1);
  });
}
