import { writeFile } from 'node:fs/promises';
import { runLive } from '../live/runner';
import { recordRun } from '../record/headless';
import { reportPlots, renderHtml } from '../report-html/html';
import { SeriesCollector } from '../report-html/collect';
import { runScenario } from '../runner/inprocess';
import type { Report } from '../runner/report';
import { progressBar } from '../runner/progress';
import { loadScenario } from '../scenario/load';
import { CliError, defineCommand } from './command';
import { hubOption } from './hub';

// `cam run`: a scenario headless (in this process, on simulation time) or live against a hub.

export const run = defineCommand({
  name: 'run',
  summary: 'run a scenario headless, faster than real time, or live against a hub (--hub); prints the JSON report',
  args: ['<scenario.json|yaml>'],
  details: `Headless runs are deterministic: the same scenario and seed give the same report, byte for byte.
Live runs (--hub) fly the agents in real time from this process; the services run as their own hub client
(or, with --external-services, in a separate \`cam services\`), and browsers watch.`,
  options: {
    out: { type: 'string', value: 'FILE', help: 'write the JSON report here instead of stdout' },
    quiet: { type: 'boolean', help: 'no progress bar and no timing line on stderr' },
    hub: { type: 'string', value: 'URL', help: 'run live against this hub (base URL or /hub endpoint)' },
    'external-services': { type: 'boolean', help: 'live: the services run elsewhere (cam services)' },
    keep: { type: 'boolean', help: 'live: leave the agents in the world at the end' },
    record: { type: 'string', value: 'FILE.mcap', help: 'headless: record every published message (log time = simulation time)' },
    html: { type: 'string', value: 'FILE.html', help: 'headless: write a self-contained report page with plots and tables' },
  },
  async run(o, [file]) {
    const live = o.hub !== undefined;
    if (!live && (o['external-services'] || o.keep)) throw new CliError(`--${o.keep ? 'keep' : 'external-services'} needs --hub (a live run)`);
    if (live && o.record !== undefined) throw new CliError('--record is for headless runs; record a live hub with cam record --hub URL --out FILE.mcap');
    if (live && o.html !== undefined) throw new CliError('--html is for headless runs (drop --hub)');
    if (o.record === '') throw new CliError('--record needs a file name (FILE.mcap)');
    if (o.html === '') throw new CliError('--html needs a file name (FILE.html)');
    const url = live ? hubOption(o.hub) : undefined;
    const scenario = await loadScenario(file);
    const bar = o.quiet ? null : progressBar(process.stderr, scenario.name);
    const onProgress = bar ? (t: number, d: number) => bar.update(t, d) : undefined;
    const collector = o.html !== undefined ? new SeriesCollector() : undefined;
    const headless = { onProgress, onPublish: collector?.observe };
    const result = url
      ? await runLive(scenario, { url, services: !o['external-services'], keep: o.keep, onProgress })
      : o.record !== undefined
        ? await recordRun(scenario, o.record, headless)
        : runScenario(scenario, headless);
    if (collector && o.html !== undefined) {
      const report = result.report as Report;
      await writeFile(o.html, renderHtml(report, reportPlots(report, collector.series())));
    }
    bar?.done();
    const text = `${JSON.stringify(result.report, null, 2)}\n`;
    if (o.out !== undefined) await writeFile(o.out, text);
    else process.stdout.write(text);
    if (!o.quiet) {
      const speedup = scenario.duration / Math.max(result.wallSeconds, 1e-9);
      process.stderr.write(`${scenario.duration} s simulated in ${result.wallSeconds.toFixed(2)} s wall (${speedup.toFixed(1)}x real time)\n`);
    }
    return 0;
  },
});
