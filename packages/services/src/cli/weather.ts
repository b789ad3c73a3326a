import { parseArgs } from 'node:util';
import { toEnu } from '../runner/places';
import { loadScenario } from '../scenario/load';
import { startWeatherService } from '../services/weatherLive';

// `cam weather --hub URL --scenario file`: the weather service (moving hazard cells) as its own process.

export const WEATHER_USAGE = `usage: cam weather --hub URL --scenario file [--margin s] [--id owner-id]

  Runs the scenario's weather.cells against a hub until SIGINT or SIGTERM: each cell appears
  'start' seconds after this process starts, and the service closes the airspace it will sweep
  around its predicted encounter with each convoy (NoFlyZone 'hazard-<id>'), lifted at the end of
  the cell's lifetime. Prints 'cam weather: ready on <url> as <id>' on stderr once subscribed.
`;

export async function runWeather(argv: string[]): Promise<number> {
  const { values } = parseArgs({
    args: argv,
    strict: true,
    options: { hub: { type: 'string' }, scenario: { type: 'string' }, margin: { type: 'string' }, id: { type: 'string' }, help: { type: 'boolean' } },
  });
  if (values.help) {
    process.stdout.write(WEATHER_USAGE);
    return 0;
  }
  if (!values.hub) throw new Error('missing --hub (the hub URL, e.g. http://localhost:8080)');
  if (!values.scenario) throw new Error('missing --scenario (a scenario file with a weather section)');
  const scenario = await loadScenario(values.scenario);
  if (!scenario.weather || scenario.weather.cells.length === 0) throw new Error(`${values.scenario}: weather.cells: the scenario has no hazard cells`);
  let margin = scenario.weather.margin;
  if (values.margin !== undefined) {
    margin = Number(values.margin);
    if (!Number.isFinite(margin) || !(margin > 0)) throw new Error(`--margin: '${values.margin}' is not a positive number`);
  }
  const base = values.hub.replace(/\/+$/, '');
  const url = base.endsWith('/hub') ? base : `${base}/hub`;
  const ownerId = values.id ?? 'cam-weather';
  const origin = scenario.world.origin;
  const running = await startWeatherService({
    url,
    ownerId,
    cells: scenario.weather.cells.map((c) => ({ ...c, center: toEnu(c.center, origin) })),
    weather: { margin, predict: scenario.weather.predict },
  });
  process.stderr.write(`cam weather: ready on ${url} as ${ownerId} (${scenario.weather.cells.length} cell(s), margin ${margin} s)\n`);
  await new Promise<void>((resolve) => {
    process.once('SIGINT', resolve);
    process.once('SIGTERM', resolve);
  });
  await running.close();
  return 0;
}
