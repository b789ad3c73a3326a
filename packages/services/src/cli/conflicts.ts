import { parseArgs } from 'node:util';
import { VehicleType } from '@cam/protocol';
import { loadScenario } from '../scenario/load';
import { ConflictServiceSpec } from '../scenario/schema';
import { startConflictService } from '../services/conflictsLive';

// `cam conflicts --hub URL`: the conflict service as its own process. Advisories go to the hub and to
// stdout as JSON lines; resolutions go to the agents through the hub as ordinary commands.

export const CONFLICTS_USAGE = `usage: cam conflicts --hub URL [--scenario file] [--rpz m] [--hpz m] [--lookahead s]
                     [--resolve off|horizontal|vertical|both] [--types quadrotor,vtol] [--agents id,id]
                     [--period s] [--id owner-id]

  Runs state-based conflict detection and MVP resolution against a hub until SIGINT or SIGTERM.
  Settings come from the scenario's services.conflicts (when given), then the flags; defaults:
  rpz 30 m, hpz 10 m, lookahead 30 s, resolve horizontal, types quadrotor,vtol, period 1 s.
  Prints 'cam conflicts: ready on <url> as <id>' on stderr once subscribed. Each ConflictAdvisory is
  published to the hub (relayed to its ConflictAdvisory subscribers) and printed as a line of JSON on stdout.
`;

const num = (v: string | undefined, name: string): number | undefined => {
  if (v === undefined) return undefined;
  const x = v.trim() === '' ? Number.NaN : Number(v);
  if (!Number.isFinite(x)) throw new Error(`--${name}: '${v}' is not a number`);
  return x;
};
const list = (v: string | undefined): string[] | undefined => (v === undefined ? undefined : v.split(',').map((s) => s.trim()).filter(Boolean));

export async function runConflicts(argv: string[]): Promise<number> {
  const { values } = parseArgs({
    args: argv,
    strict: true,
    options: {
      hub: { type: 'string' }, scenario: { type: 'string' }, rpz: { type: 'string' }, hpz: { type: 'string' }, lookahead: { type: 'string' },
      resolve: { type: 'string' }, types: { type: 'string' }, agents: { type: 'string' }, period: { type: 'string' }, id: { type: 'string' },
      help: { type: 'boolean' },
    },
  });
  if (values.help) {
    process.stdout.write(CONFLICTS_USAGE);
    return 0;
  }
  if (!values.hub) throw new Error('missing --hub (the hub URL, e.g. http://localhost:8080)');
  const base = values.scenario ? (await loadScenario(values.scenario)).services.conflicts ?? {} : {};
  const types = list(values.types);
  types?.forEach((t, i) => {
    if (!VehicleType.safeParse(t).success) throw new Error(`--types: entry ${i} '${t}' is not a vehicle type (${VehicleType.options.join(', ')})`);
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
    throw new Error(`--${String(issue.path[0])}: ${issue.message}`);
  }
  const url = values.hub.replace(/\/+$/, '').endsWith('/hub') ? values.hub.replace(/\/+$/, '') : `${values.hub.replace(/\/+$/, '')}/hub`;
  const ownerId = values.id ?? 'cam-conflicts';
  const running = await startConflictService({
    url,
    ownerId,
    conflicts: parsed.data,
    onAdvisory: (a) => process.stdout.write(`${JSON.stringify(a)}\n`),
  });
  const c = parsed.data;
  process.stderr.write(`cam conflicts: ready on ${url} as ${ownerId} (rpz ${c.rpz} m, hpz ${c.hpz} m, lookahead ${c.lookahead} s, resolve ${c.resolve})\n`);
  await new Promise<void>((resolve) => {
    process.once('SIGINT', resolve);
    process.once('SIGTERM', resolve);
  });
  await running.close();
  return 0;
}
