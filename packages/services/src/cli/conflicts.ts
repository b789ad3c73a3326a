import { VehicleType } from '@cam/protocol';
import { loadScenario } from '../scenario/load';
import { ConflictServiceSpec } from '../scenario/schema';
import { startConflictService } from '../services/conflictsLive';
import { CliError, defineCommand, untilSignal } from './command';
import { hubOption } from './hub';

// `cam conflicts --hub URL`: the conflict service as its own process. Advisories go to the hub and to
// stdout as JSON lines; resolutions go to the agents through the hub as ordinary commands.

const num = (v: string | undefined, name: string): number | undefined => {
  if (v === undefined) return undefined;
  const x = v.trim() === '' ? Number.NaN : Number(v);
  if (!Number.isFinite(x)) throw new CliError(`--${name}: '${v}' is not a number`);
  return x;
};
const list = (v: string | undefined): string[] | undefined => (v === undefined ? undefined : v.split(',').map((s) => s.trim()).filter(Boolean));

export const conflicts = defineCommand({
  name: 'conflicts',
  summary: 'run the conflict detection and resolution service against a hub until interrupted',
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    scenario: { type: 'string', value: 'file', help: "take settings from the scenario's services.conflicts" },
    rpz: { type: 'string', value: 'm', help: 'protected zone radius (default 30)' },
    hpz: { type: 'string', value: 'm', help: 'protected zone half-height (default 10)' },
    lookahead: { type: 'string', value: 's', help: 'projection horizon (default 30)' },
    resolve: { type: 'string', value: 'mode', help: 'off, horizontal (default), vertical or both' },
    types: { type: 'string', value: 'list', help: 'vehicle types that resolve, comma list (default quadrotor,vtol)' },
    agents: { type: 'string', value: 'list', help: 'agent ids that resolve, comma list' },
    period: { type: 'string', value: 's', help: 'detection period (default 1)' },
    id: { type: 'string', value: 'owner-id', help: 'owner id of the service (default cam-conflicts)' },
  },
  details: `Runs state-based conflict detection and MVP resolution against a hub until SIGINT or SIGTERM.
Settings come from the scenario's services.conflicts (when given), then the flags. Prints
'cam conflicts: ready on <url> as <id>' on stderr once subscribed. Each ConflictAdvisory is published
to the hub (relayed to its ConflictAdvisory subscribers) and printed as a line of JSON on stdout.
`,
  run: (values) => runConflicts(values),
});

interface ConflictsValues {
  hub: string | undefined; scenario: string | undefined; rpz: string | undefined; hpz: string | undefined; lookahead: string | undefined;
  resolve: string | undefined; types: string | undefined; agents: string | undefined; period: string | undefined; id: string | undefined;
}

async function runConflicts(values: ConflictsValues): Promise<number> {
  const url = hubOption(values.hub);
  const base = values.scenario ? (await loadScenario(values.scenario)).services.conflicts ?? {} : {};
  const types = list(values.types);
  types?.forEach((t, i) => {
    if (!VehicleType.safeParse(t).success) throw new CliError(`--types: entry ${i} '${t}' is not a vehicle type (${VehicleType.options.join(', ')})`);
  });
  const parsed = ConflictServiceSpec.safeParse({
    ...base,
    ...(values.rpz !== undefined ? { rpz: num(values.rpz, 'rpz') } : {}),
    ...(values.hpz !== undefined ? { hpz: num(values.hpz, 'hpz') } : {}),
    ...(values.lookahead !== undefined ? { lookahead: num(values.lookahead, 'lookahead') } : {}),
    ...(values.period !== undefined ? { period: num(values.period, 'period') } : {}),
    ...(values.resolve !== undefined ? { resolve: values.resolve } : {}),
    ...(types ? { types } : {}),
    ...(values.agents !== undefined ? { agents: list(values.agents) } : {}),
  });
  if (!parsed.success) {
    const issue = parsed.error.issues[0];
    throw new CliError(`--${String(issue.path[0])}: ${issue.message}`);
  }
  const ownerId = values.id ?? 'cam-conflicts';
  const running = await startConflictService({
    url,
    ownerId,
    conflicts: parsed.data,
    onAdvisory: (a) => process.stdout.write(`${JSON.stringify(a)}\n`),
  });
  const c = parsed.data;
  process.stderr.write(`cam conflicts: ready on ${url} as ${ownerId} (rpz ${c.rpz} m, hpz ${c.hpz} m, lookahead ${c.lookahead} s, resolve ${c.resolve})\n`);
  await untilSignal();
  await running.close();
  return 0;
}
