import { writeFile } from 'node:fs/promises';
import { parseArgs } from './cli/args';
import { runScenario } from './runner/inprocess';
import { progressBar } from './runner/progress';
import { loadScenario, ScenarioError } from './scenario/load';

// The `cam` command line.

const USAGE = `usage: cam <command> [options]

  cam run <scenario.json|yaml> [--out report.json] [--quiet]
        run a scenario headless in this process, faster than real time; prints the JSON report
        (or writes it to --out). Deterministic: the same scenario and seed give the same report.
`;

export async function main(argv: string[]): Promise<number> {
  const [command, ...rest] = argv;
  try {
    switch (command) {
      case 'run':
        return await run(rest);
      case undefined:
      case 'help':
      case '--help':
      case '-h':
        process.stdout.write(USAGE);
        return command === undefined ? 2 : 0;
      default:
        process.stderr.write(`cam: unknown command '${command}'\n${USAGE}`);
        return 2;
    }
  } catch (err) {
    process.stderr.write(`cam ${command}: ${err instanceof ScenarioError ? err.message : (err as Error).message}\n`);
    return 1;
  }
}

async function run(argv: string[]): Promise<number> {
  const args = parseArgs(argv, ['quiet']);
  const file = args.positional[0];
  if (!file) throw new Error('give a scenario file: cam run <scenario>');
  const scenario = await loadScenario(file);
  const bar = args.options.has('quiet') ? null : progressBar(process.stderr, scenario.name);
  const result = runScenario(scenario, { onProgress: bar ? (t, d) => bar.update(t, d) : undefined });
  bar?.done();
  const text = `${JSON.stringify(result.report, null, 2)}\n`;
  const out = args.options.get('out');
  if (typeof out === 'string') await writeFile(out, text);
  else process.stdout.write(text);
  if (!args.options.has('quiet')) {
    process.stderr.write(`${scenario.duration} s simulated in ${result.wallSeconds.toFixed(2)} s wall (${result.speedup.toFixed(1)}x real time)\n`);
  }
  return 0;
}
