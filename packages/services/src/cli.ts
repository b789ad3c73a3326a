import { existsSync } from 'node:fs';
import { writeFile } from 'node:fs/promises';
import { fileURLToPath } from 'node:url';
import { parseArgs } from './cli/args';
import { hubUrl, operatorSar, runServices, tokenCommand } from './cli/commands';
import { runLive } from './live/runner';
import { runScenario } from './runner/inprocess';
import { progressBar } from './runner/progress';
import { loadScenario, ScenarioError } from './scenario/load';

// The `cam` command line.

const USAGE = `usage: cam <command> [options]

  cam run <scenario.json|yaml> [--out report.json] [--quiet]
        run a scenario headless in this process, faster than real time; prints the JSON report
        (or writes it to --out). Deterministic: the same scenario and seed give the same report.
  cam run <scenario> --hub URL [--external-services] [--keep] [--out report.json] [--quiet]
        run it live against a hub, in real time: this process owns the agents, the services run as
        their own hub client (or, with --external-services, in a separate \`cam services\`), browsers watch.
        --keep leaves the agents in the world at the end.
  cam services --hub URL [--scenario file] [--swath m] [--units n] [--altitude m] [--speed m/s] [--buffer m]
        run the convoy and SAR services against a hub until interrupted. SAR units are spawned here
        (--units, default 4) unless the scenario's services.sar.units names existing agents.
  cam sar --hub URL --lat deg --lon deg --radius m [--minutes 15] [--id id] [--name text] [--wait]
        announce a SAR operation as an operator; --wait follows it until it ends.
  cam token --role ROLE [--role ROLE ...] [--sub NAME] [--ttl 1h]
        print a bearer token signed with this machine's hub key (give it to clients as CAM_TOKEN).
  cam worker --hub URL [...]
        run a headless worker that adopts agents whose owner left.

  worker, services and sar connect with the bearer token in CAM_TOKEN when it is set.
`;

export async function main(argv: string[]): Promise<number> {
  const [command, ...rest] = argv;
  try {
    switch (command) {
      case 'run':
        return await run(rest);
      case 'services':
        return await runServices(rest);
      case 'sar':
        return await operatorSar(rest);
      case 'worker':
        return await worker(rest);
      case 'token':
        return await tokenCommand(rest);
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
  const onProgress = bar ? (t: number, d: number) => bar.update(t, d) : undefined;
  const hub = args.options.get('hub');
  if (hub === true) throw new Error('--hub needs the hub URL, e.g. --hub http://localhost:8080');
  let result: { report: unknown; wallSeconds: number; speedup?: number };
  if (typeof hub === 'string') {
    result = await runLive(scenario, { url: hubUrl(hub), services: !args.options.has('external-services'), keep: args.options.has('keep'), onProgress });
  } else {
    result = runScenario(scenario, { onProgress });
  }
  bar?.done();
  const text = `${JSON.stringify(result.report, null, 2)}\n`;
  const out = args.options.get('out');
  if (typeof out === 'string') await writeFile(out, text);
  else process.stdout.write(text);
  if (!args.options.has('quiet')) {
    const speedup = scenario.duration / Math.max(result.wallSeconds, 1e-9);
    process.stderr.write(`${scenario.duration} s simulated in ${result.wallSeconds.toFixed(2)} s wall (${speedup.toFixed(1)}x real time)\n`);
  }
  return 0;
}

/** The headless worker lives in ./worker; it reads its own arguments. */
async function worker(argv: string[]): Promise<number> {
  const entry = fileURLToPath(new URL('./worker/main.ts', import.meta.url));
  if (!existsSync(entry)) throw new Error('the headless worker is not part of this build');
  process.argv = [process.argv[0], entry, ...argv];
  await import(entry);
  return new Promise<number>(() => {}); // the worker runs until it is stopped
}

