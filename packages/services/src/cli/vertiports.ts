import { loadScenario } from '../scenario/load';
import { envToken } from '../auth/env-token';
import { startVertiportService } from '../vertiports/live';
import { specSites, VertiportsSpec } from '../vertiports/spec';
import { CliError, defineCommand, number, untilSignal } from './command';
import { hubOption } from './hub';

// `cam vertiports --hub URL`: the vertiport and slot-scheduling service as its own process.

export const vertiports = defineCommand({
  name: 'vertiports',
  summary: 'run the vertiport service (pads, slots, queues) against a hub until SIGINT/SIGTERM',
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    scenario: { type: 'string', value: 'file', help: "take the vertiports and scheduling settings from the scenario's vertiports section" },
    policy: { type: 'string', value: 'name', help: 'fcfs or rolling-horizon (default: the scenario\'s, else rolling-horizon)' },
    horizon: { type: 'string', value: 's', help: 'rolling horizon: seconds before its start at which a slot freezes (default 120)' },
    id: { type: 'string', value: 'owner-id', help: 'owner id of the service (default cam-vertiports)' },
  },
  details: `Announces its vertiports (default: the three of the default world, Oracle Park, the Ferry
Building and Mission Bay) and takes on vertiports other clients announce (the web panel's), answers
RequestVertiportSlot with VertiportSlot messages and republishes each vertiport (pad status, queue)
on every change and every 2 s. Prints 'cam vertiports: ready on <url> as <id>' on stderr once subscribed.
`,
  async run(values) {
    const url = hubOption(values.hub);
    const base = values.scenario ? (await loadScenario(values.scenario)).vertiports ?? VertiportsSpec.parse({}) : VertiportsSpec.parse({});
    if (values.policy !== undefined && values.policy !== 'fcfs' && values.policy !== 'rolling-horizon') {
      throw new CliError(`--policy: '${values.policy}' is not a policy (fcfs, rolling-horizon)`);
    }
    const policy = (values.policy as 'fcfs' | 'rolling-horizon' | undefined) ?? base.policy;
    const horizon = number('horizon', values.horizon, { min: 1, max: 3_600 }, base.horizon);
    const ownerId = values.id ?? 'cam-vertiports';
    const sites = specSites(base);
    const running = await startVertiportService({ url, ownerId, sites, policy, horizon, window: base.window, maxShift: base.maxShift, ...envToken() });
    process.stderr.write(`cam vertiports: ready on ${url} as ${ownerId} (${sites.length} vertiport(s), policy ${policy})\n`);
    await untilSignal();
    await running.close();
    return 0;
  },
});
