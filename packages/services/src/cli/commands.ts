import type { SarOperation } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { startServices } from '../live/services';
import { toEnu } from '../runner/places';
import { loadScenario } from '../scenario/load';
import { ServicesSpec } from '../scenario/schema';
import { num, parseArgs, str } from './args';
import { envAccessToken, envToken } from './env-token';
export { tokenCommand } from './token';

// `cam services` and `cam sar`: the services as a standalone hub client, and an operator's SAR announcement.

/** Accepts the hub's base URL or its /hub endpoint. */
export const hubUrl = (url: string): string => {
  const trimmed = url.replace(/\/+$/, '');
  return trimmed.endsWith('/hub') ? trimmed : `${trimmed}/hub`;
};

export async function runServices(argv: string[]): Promise<number> {
  const args = parseArgs(argv);
  const url = hubUrl(str(args, 'hub'));
  const file = args.options.get('scenario');
  const scenario = typeof file === 'string' ? await loadScenario(file) : null;
  const spec = scenario?.services ?? ServicesSpec.parse({});
  const origin = scenario?.world.origin;
  const sar = {
    ...spec.sar,
    swath: num(args, 'swath', 1, 2_000, spec.sar.swath),
    altitude: num(args, 'altitude', 5, 3_000, spec.sar.altitude),
    speed: num(args, 'speed', 0.5, 150, spec.sar.speed),
    spawn: spec.sar.spawn
      ? { count: spec.sar.spawn.count, base: origin ? toEnu(spec.sar.spawn.base, origin) : undefined }
      : { count: num(args, 'units', 1, 64, 4) },
  };
  const convoy = { ...spec.convoy, buffer: num(args, 'buffer', 0, 10_000, spec.convoy.buffer) };
  const ownerId = str(args, 'id', 'cam-services');
  const running = await startServices({ url, ownerId, convoy, sar, adoptPlans: true, ...envToken() });
  process.stderr.write(`cam services: ready on ${url} as ${ownerId} (SAR swath ${sar.swath} m, convoy buffer ${convoy.buffer} m)\n`);
  await new Promise<void>((resolve) => {
    process.once('SIGINT', resolve);
    process.once('SIGTERM', resolve);
  });
  await running.close();
  return 0;
}

export async function operatorSar(argv: string[]): Promise<number> {
  const args = parseArgs(argv, ['wait']);
  const url = hubUrl(str(args, 'hub'));
  const lat = num(args, 'lat', -90, 90);
  const lon = num(args, 'lon', -180, 180);
  const radius = num(args, 'radius', 1, 50_000);
  const minutes = num(args, 'minutes', 0.1, 24 * 60, 15);
  const id = str(args, 'id', `sar-${Date.now().toString(36)}`);
  const ownerId = `cam-operator-${process.pid}`;
  const client = await CamClient.connect({ url, ownerId, ownerKind: 'external', name: 'SAR operator', reconnect: false, ...envAccessToken() });
  try {
    const now = client.hubNow();
    const op: SarOperation = {
      id,
      name: str(args, 'name', `SAR at ${lat.toFixed(4)}, ${lon.toFixed(4)}`),
      area: { kind: 'circle', center: { lat, lon }, radius },
      status: 'announced',
      start: Math.round(now),
      end: Math.round(now + minutes * 60_000),
      issuedBy: ownerId,
    };
    let ended: (op: SarOperation) => void = () => {};
    const done = new Promise<SarOperation>((resolve) => (ended = resolve));
    if (args.options.has('wait')) {
      client.on('SarOperation', (o) => {
        if (o.id !== id) return;
        process.stderr.write(`${o.id}: ${o.status}${o.coverage !== undefined ? `, coverage ${(o.coverage * 100).toFixed(1)}%` : ''}\n`);
        if (o.status === 'ended') ended(o);
      });
      await client.subscribe({ topics: ['SarOperation'] });
    }
    await client.publishSarOperation(op);
    process.stdout.write(`${id}\n`);
    if (args.options.has('wait')) {
      const timeout = new Promise<null>((resolve) => setTimeout(() => resolve(null), minutes * 60_000 + 30_000).unref());
      const last = await Promise.race([done, timeout]);
      if (!last) throw new Error(`operation ${id} did not end within its window`);
    }
    return 0;
  } finally {
    await client.close();
  }
}
