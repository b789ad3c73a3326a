import { existsSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { defineCommand, number, oneOf } from './command';
import { hubOption } from './hub';

// `cam worker`: the options are checked here, strictly; the worker's entry point (src/worker/main.ts) then runs
// with them until it is stopped.

export const worker = defineCommand({
  name: 'worker',
  summary: 'run a headless worker that adopts agents whose owner left, until SIGINT/SIGTERM',
  details: 'CAM_HUB_URL stands in for --hub.',
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    capacity: { type: 'string', value: 'n', help: 'agents this worker adopts, 1-100000 (default 1000)' },
    id: { type: 'string', value: 'ownerId', help: "this worker's owner id" },
    name: { type: 'string', value: 'text', help: 'display name' },
    protocol: { type: 'string', value: 'json|messagepack', help: 'hub protocol (default json)' },
  },
  async run(o) {
    hubOption(o.hub ?? process.env.CAM_HUB_URL);
    number('capacity', o.capacity, { min: 1, max: 100_000, integer: true }, 1_000);
    oneOf('protocol', o.protocol, ['json', 'messagepack'], 'json');
    const entry = fileURLToPath(new URL('../worker/main.ts', import.meta.url));
    if (!existsSync(entry)) throw new Error('the headless worker is not part of this build');
    const argv: string[] = [];
    for (const name of ['hub', 'capacity', 'id', 'name', 'protocol'] as const) if (o[name] !== undefined) argv.push(`--${name}=${o[name]}`);
    process.argv = [process.argv[0], entry, ...argv];
    await import(entry);
    return new Promise<number>(() => {}); // the worker runs until it is stopped
  },
});
