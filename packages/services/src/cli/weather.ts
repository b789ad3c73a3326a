import { toEnu } from '../scenario/places';
import { loadScenario } from '../scenario/load';
import { startWeatherService } from '../services/weatherLive';
import { CliError, defineCommand, number, required, untilSignal } from './command';
import { hubOption } from './hub';

// `cam weather --hub URL --scenario file`: the weather service (moving hazard cells) as its own process.

export const weather = defineCommand({
  name: 'weather',
  summary: "run a scenario's moving hazard cells against a hub: zones ahead of convoys",
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    scenario: { type: 'string', value: 'file', help: 'a scenario file with a weather section (required)' },
    margin: { type: 'string', value: 's', help: "time margin around a predicted encounter (default the scenario's)" },
    id: { type: 'string', value: 'owner-id', help: 'owner id of the service (default cam-weather)' },
  },
  details: `Runs the scenario's weather.cells against a hub until SIGINT or SIGTERM: each cell appears
'start' seconds after this process starts, and the service closes the airspace it will sweep
around its predicted encounter with each convoy (NoFlyZone 'hazard-<id>'), lifted at the end of
the cell's lifetime. Prints 'cam weather: ready on <url> as <id>' on stderr once subscribed.
`,
  async run(values) {
  const url = hubOption(values.hub);
  const file = required('scenario', values.scenario, 'file (a scenario with a weather section)');
  const scenario = await loadScenario(file);
  if (!scenario.weather || scenario.weather.cells.length === 0) throw new CliError(`${file}: weather.cells: the scenario has no hazard cells`);
  let margin = scenario.weather.margin;
  if (values.margin !== undefined) margin = number('margin', values.margin, { min: Number.MIN_VALUE, max: 86_400 });
  const ownerId = values.id ?? 'cam-weather';
  const origin = scenario.world.origin;
  const running = await startWeatherService({
    url,
    ownerId,
    cells: scenario.weather.cells.map((c) => ({ ...c, center: toEnu(c.center, origin) })),
    weather: { margin, predict: scenario.weather.predict },
  });
  process.stderr.write(`cam weather: ready on ${url} as ${ownerId} (${scenario.weather.cells.length} cell(s), margin ${margin} s)\n`);
  await untilSignal();
  await running.close();
  return 0;
  },
});
