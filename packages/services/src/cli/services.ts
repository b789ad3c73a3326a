import { startServices } from '../live/services';
import { toEnu } from '../scenario/places';
import { loadScenario } from '../scenario/load';
import { ServicesSpec } from '../scenario/schema';
import { defineCommand, number, untilSignal } from './command';
import { hubOption } from './hub';
import { envToken } from '../auth/env-token';

// `cam services`: the convoy and SAR services as a standalone hub client.

export const services = defineCommand({
  name: 'services',
  summary: 'run the convoy and SAR services against a hub until SIGINT/SIGTERM',
  details: `SAR units are spawned here (--units, default 4) unless the scenario's services.sar.units names existing
agents. Prints "cam services: ready on <url> as <ownerId> ..." on stderr once subscribed.`,
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    scenario: { type: 'string', value: 'FILE', help: "use this scenario's services section" },
    swath: { type: 'string', value: 'm', help: 'SAR sensor swath, 1-2000 m' },
    units: { type: 'string', value: 'n', help: 'SAR quadrotors to spawn, 1-64 (default 4)' },
    altitude: { type: 'string', value: 'm', help: 'SAR search altitude, 5-3000 m' },
    speed: { type: 'string', value: 'm/s', help: 'SAR search speed, 0.5-150 m/s' },
    buffer: { type: 'string', value: 'm', help: 'convoy reroute buffer around zones, 0-10000 m' },
    id: { type: 'string', value: 'ownerId', help: "this client's owner id (default cam-services)" },
  },
  async run(o) {
    const url = hubOption(o.hub);
    const scenario = o.scenario ? await loadScenario(o.scenario) : null;
    const spec = scenario?.services ?? ServicesSpec.parse({});
    const origin = scenario?.world.origin;
    const sar = {
      ...spec.sar,
      swath: number('swath', o.swath, { min: 1, max: 2_000 }, spec.sar.swath),
      altitude: number('altitude', o.altitude, { min: 5, max: 3_000 }, spec.sar.altitude),
      speed: number('speed', o.speed, { min: 0.5, max: 150 }, spec.sar.speed),
      spawn: spec.sar.spawn
        ? { count: spec.sar.spawn.count, base: origin ? toEnu(spec.sar.spawn.base, origin) : undefined }
        : { count: number('units', o.units, { min: 1, max: 64, integer: true }, 4) },
    };
    const convoy = { ...spec.convoy, buffer: number('buffer', o.buffer, { min: 0, max: 10_000 }, spec.convoy.buffer) };
    const ownerId = o.id ?? 'cam-services';
    const running = await startServices({ url, ownerId, convoy, sar, adoptPlans: true, ...envToken() });
    process.stderr.write(`cam services: ready on ${url} as ${ownerId} (SAR swath ${sar.swath} m, convoy buffer ${convoy.buffer} m)\n`);
    await untilSignal();
    await running.close();
    return 0;
  },
});
