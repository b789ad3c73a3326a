import cliProgress from 'cli-progress';
import { access } from 'node:fs/promises';
import { GridError, parseSeeds as readSeeds, parseSet as readSet } from '../sweep/grid';
import { runSweep, summaryTable } from '../sweep/sweep';
import { CliError, defineCommand, number, required } from './command';

// `cam sweep`: a scenario over seeds x parameter values, in parallel child processes.

export const sweep = defineCommand({
  name: 'sweep',
  summary: 'run a scenario headless over seeds x parameter values in parallel; writes DIR/runs.csv and DIR/summary.json',
  args: ['<scenario.json|yaml>'],
  details: `Each --set PATH=V1,V2,... names a scenario field by its dotted path (array items by index, e.g.
convoys.0.speed) and the values to try; several --set make a grid of every combination. Each run is the
scenario with that seed and those values, checked against the scenario schema before any run starts, and is
deterministic. runs.csv has one row per run (run, seed, each parameter, every report metric); summary.json the
mean, standard deviation and 95% interval of the mean per metric and parameter combination, also printed as a
table on stdout. The progress bar goes to stderr (a line every 2 s when stderr is not a terminal).`,
  options: {
    seeds: { type: 'string', value: '1..20', help: 'seeds: a range a..b, a list a,b,c, or both (default: the scenario\'s own)' },
    set: { type: 'string', value: 'PATH=V1,V2', help: 'a scenario field and the values to try', multiple: true },
    jobs: { type: 'string', value: 'n', help: 'child processes, 1-64 (default: the number of cores)' },
    out: { type: 'string', value: 'DIR', help: 'where to write runs.csv and summary.json' },
    quiet: { type: 'boolean', help: 'no progress bar and no table' },
  },
  async run(o, [file]) {
    const out = required('out', o.out, 'DIR');
    const sets = o.set.map(parseSet);
    const jobs = o.jobs === undefined ? undefined : number('jobs', o.jobs, { min: 1, max: 64, integer: true });
    await access(file).catch(() => {
      throw new CliError(`no such scenario: ${file}`);
    });
    let seeds: number[];
    if (o.seeds !== undefined) seeds = parseSeeds(o.seeds);
    else {
      const { loadScenario } = await import('../scenario/load');
      seeds = [(await loadScenario(file)).seed];
    }
    const bar = o.quiet
      ? null
      : new cliProgress.SingleBar(
          { stream: process.stderr, format: 'sweep [{bar}] {value}/{total} runs | {duration_formatted} elapsed, {eta_formatted} left', noTTYOutput: !process.stderr.isTTY, notTTYSchedule: 2_000, hideCursor: true },
          cliProgress.Presets.legacy,
        );
    let started = false;
    try {
      const summary = await runSweep({
        file,
        seeds,
        sets,
        jobs,
        out,
        onWarning: (m) => process.stderr.write(`cam sweep: warning: ${m}\n`),
        onProgress: (done, total) => {
          if (!bar) return;
          if (!started) (bar.start(total, 0), (started = true));
          bar.update(done);
        },
      });
      if (started) bar!.stop();
      if (!o.quiet) process.stdout.write(summaryTable(summary));
      process.stderr.write(`cam sweep: ${summary.runs} runs; wrote ${out}/runs.csv and ${out}/summary.json\n`);
      return 0;
    } finally {
      if (started) bar!.stop();
    }
  },
});

// The grid's reading errors are mistakes in how the command was called (exit 1, with a pointer to --help).
function asCliError<T>(read: () => T): T {
  try {
    return read();
  } catch (err) {
    if (err instanceof GridError) throw new CliError(err.message);
    throw err;
  }
}
const parseSet = (text: string) => asCliError(() => readSet(text));
const parseSeeds = (text: string) => asCliError(() => readSeeds(text));
