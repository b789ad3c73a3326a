import { fork, type ChildProcess } from 'node:child_process';
import { mkdir, readFile, writeFile } from 'node:fs/promises';
import { availableParallelism } from 'node:os';
import { basename, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parse as parseYaml } from 'yaml';
import { parseScenario } from '../scenario/load';
import type { RunReply, RunRequest } from './child';
import { applyRun, makeGrid, type GridRun, type ParamSet, type ParamValue } from './grid';
import { flattenReport } from './metrics';
import { stat, type Stat } from './stats';

// `cam sweep`: a scenario over seeds x parameter values, each run headless in one of `jobs` child processes,
// collected in grid order (not finishing order), so that the same sweep writes the same files byte for byte.

export interface SweepOptions {
  file: string;
  seeds: number[];
  sets: ParamSet[];
  jobs?: number;
  out: string;
  onProgress?: (done: number, total: number) => void;
  onWarning?: (message: string) => void;
}

export interface SummaryGroup {
  params: Record<string, ParamValue>;
  runs: number;
  metrics: Record<string, Stat>;
}

export interface SweepSummary {
  scenario: string;
  file: string;
  seeds: number[];
  parameters: Record<string, ParamValue[]>;
  runs: number;
  /** One group per combination of parameter values (per value, with one --set), seeds pooled. */
  groups: SummaryGroup[];
}

const CHILD = fileURLToPath(new URL('./child.ts', import.meta.url));
const TSX = import.meta.resolve('tsx');

export async function runSweep(options: SweepOptions): Promise<SweepSummary> {
  const text = await readFile(options.file, 'utf8');
  const name = basename(options.file);
  const base = parseScenario(text, name); // the file itself must be valid first
  // A vertiport fleet's demand is drawn from the seed too.
  if (!base.traffic && !base.variation && !base.vertiports?.fleet) {
    options.onWarning?.(`${name} has neither traffic nor variation: every seed gives the same run (see "variation" in the scenario docs)`);
  }
  const raw: unknown = parseYaml(text);
  const grid = makeGrid(options.seeds, options.sets);
  // Every run's scenario is checked here, so that a bad value stops the sweep before any run starts.
  const requests: RunRequest[] = grid.map((run) => {
    const doc = applyRun(raw, run);
    const label = `${name} (seed ${run.seed}${Object.entries(run.params).map(([k, v]) => `, ${k}=${v}`).join('')})`;
    const runText = JSON.stringify(doc);
    parseScenario(runText, label);
    return { index: run.index, name: label, text: runText };
  });
  const reports = await runAll(requests, Math.max(1, Math.min(options.jobs ?? availableParallelism(), requests.length)), options.onProgress);

  const rows = reports.map((r) => flattenReport(r));
  const columns: string[] = [];
  const seen = new Set<string>();
  for (const row of rows) for (const k of row.keys()) if (!seen.has(k)) (seen.add(k), columns.push(k));
  const paths = options.sets.map((s) => s.path);
  await mkdir(options.out, { recursive: true });
  await writeFile(join(options.out, 'runs.csv'), toCsv(grid, paths, columns, rows));
  const summary = summarize(base.name, options.file, options.seeds, options.sets, grid, columns, rows);
  await writeFile(join(options.out, 'summary.json'), `${JSON.stringify(summary, null, 2)}\n`);
  return summary;
}

function runAll(requests: RunRequest[], jobs: number, onProgress?: (done: number, total: number) => void): Promise<unknown[]> {
  return new Promise((resolve, reject) => {
    const reports: unknown[] = new Array(requests.length);
    onProgress?.(0, requests.length);
    const children: ChildProcess[] = [];
    let next = 0;
    let done = 0;
    let failed = false;
    const stop = (err: Error | null) => {
      for (const c of children) if (c.connected) c.disconnect();
      if (err) reject(err);
      else resolve(reports);
    };
    const busy = new Set<ChildProcess>();
    const feed = (child: ChildProcess) => {
      if (next < requests.length) {
        busy.add(child);
        child.send(requests[next++]);
      } else if (child.connected) child.disconnect();
    };
    for (let j = 0; j < jobs; j++) {
      const child = fork(CHILD, [], { execArgv: ['--import', TSX], stdio: ['ignore', 'ignore', 'pipe', 'ipc'] });
      let stderr = '';
      child.stderr!.on('data', (d: Buffer) => (stderr = (stderr + d.toString()).slice(-2_000)));
      children.push(child);
      child.on('message', (reply: RunReply) => {
        if (failed) return;
        if ('error' in reply) {
          failed = true;
          return stop(new Error(`run ${reply.index + 1} (${requests[reply.index].name}) failed: ${reply.error}`));
        }
        busy.delete(child);
        reports[reply.index] = reply.report;
        onProgress?.(++done, requests.length);
        if (done === requests.length) stop(null);
        else feed(child);
      });
      child.on('exit', (code, signal) => {
        // A child that ended with no run in hand was told to (no runs left); one with a run died.
        if (failed || !busy.has(child)) return;
        failed = true;
        stop(new Error(`a sweep process ended early (${signal ?? `exit ${code}`}): ${stderr.trim()}`));
      });
      feed(child);
    }
  });
}

const csvCell = (v: string): string => (/[",\n]/.test(v) ? `"${v.replace(/"/g, '""')}"` : v);

function toCsv(grid: GridRun[], paths: string[], columns: string[], rows: Map<string, number>[]): string {
  const lines = [['run', 'seed', ...paths, ...columns].map(csvCell).join(',')];
  grid.forEach((run, i) => {
    const cells = [String(run.index + 1), String(run.seed), ...paths.map((p) => String(run.params[p])), ...columns.map((c) => (rows[i].has(c) ? String(rows[i].get(c)) : ''))];
    lines.push(cells.map(csvCell).join(','));
  });
  return `${lines.join('\n')}\n`;
}

function summarize(scenario: string, file: string, seeds: number[], sets: ParamSet[], grid: GridRun[], columns: string[], rows: Map<string, number>[]): SweepSummary {
  const groups = new Map<string, { params: Record<string, ParamValue>; members: number[] }>();
  grid.forEach((run, i) => {
    const key = JSON.stringify(run.params);
    if (!groups.has(key)) groups.set(key, { params: run.params, members: [] });
    groups.get(key)!.members.push(i);
  });
  return {
    scenario,
    file,
    seeds,
    parameters: Object.fromEntries(sets.map((s) => [s.path, s.values])),
    runs: grid.length,
    groups: [...groups.values()].map(({ params, members }) => {
      const metrics: Record<string, Stat> = {};
      for (const c of columns) {
        const values = members.flatMap((i) => (rows[i].has(c) ? [rows[i].get(c)!] : []));
        if (values.length > 0) metrics[c] = stat(values);
      }
      return { params, runs: members.length, metrics };
    }),
  };
}

/** The summary as a text table: one row per metric, one column per group (mean +- sd, and the 95% interval). */
export function summaryTable(summary: SweepSummary): string {
  const heads = summary.groups.map((g) => (Object.keys(g.params).length ? Object.entries(g.params).map(([k, v]) => `${k.split('.').pop()}=${v}`).join(' ') : 'all'));
  const metrics = [...new Set(summary.groups.flatMap((g) => Object.keys(g.metrics)))];
  const fmt = (x: number) => (Math.abs(x) >= 1e5 || (x !== 0 && Math.abs(x) < 1e-3) ? x.toExponential(2) : Number(x.toPrecision(4)).toString());
  const cells = metrics.map((m) => summary.groups.map((g) => {
    const s = g.metrics[m];
    return s ? `${fmt(s.mean)} ± ${fmt(s.sd)} [${fmt(s.ci95[0])}, ${fmt(s.ci95[1])}]` : '-';
  }));
  const w0 = Math.max(6, ...metrics.map((m) => m.length));
  const widths = heads.map((h, j) => Math.max(h.length, ...cells.map((r) => r[j].length)));
  const line = (first: string, rest: string[]) => `${first.padEnd(w0)}  ${rest.map((c, j) => c.padEnd(widths[j])).join('  ')}`.trimEnd();
  const out = [
    `${summary.scenario}: ${summary.runs} runs, seeds ${summary.seeds.length} per group; mean ± sd [95% interval of the mean]`,
    line('metric', heads),
    line('-'.repeat(w0), widths.map((w) => '-'.repeat(w))),
    ...metrics.map((m, i) => line(m, cells[i])),
  ];
  return `${out.join('\n')}\n`;
}
