import type { SarOperation } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { defineCommand, number } from './command';
import { hubOption } from './hub';
import { envAccessToken } from '../auth/env-token';

// `cam sar`: an operator's SAR announcement.

export const sar = defineCommand({
  name: 'sar',
  summary: 'announce a SAR operation as an operator; prints its id on stdout',
  options: {
    hub: { type: 'string', value: 'URL', help: "the hub's base URL or its /hub endpoint" },
    lat: { type: 'string', value: 'deg', help: 'centre latitude, -90 to 90' },
    lon: { type: 'string', value: 'deg', help: 'centre longitude, -180 to 180' },
    radius: { type: 'string', value: 'm', help: 'area radius, 1-50000 m' },
    minutes: { type: 'string', value: 'min', help: 'length of the window, 0.1-1440 (default 15)' },
    id: { type: 'string', value: 'id', help: 'operation id (default sar-<time>)' },
    name: { type: 'string', value: 'text', help: 'display name' },
    wait: { type: 'boolean', help: 'follow the operation until it ends' },
  },
  async run(o) {
    const url = hubOption(o.hub);
    const lat = number('lat', o.lat, { min: -90, max: 90 });
    const lon = number('lon', o.lon, { min: -180, max: 180 });
    const radius = number('radius', o.radius, { min: 1, max: 50_000 });
    const minutes = number('minutes', o.minutes, { min: 0.1, max: 24 * 60 }, 15);
    const id = o.id ?? `sar-${Date.now().toString(36)}`;
    const ownerId = `cam-operator-${process.pid}`;
    const client = await CamClient.connect({ url, ownerId, ownerKind: 'external', name: 'SAR operator', reconnect: false, ...envAccessToken() });
    try {
      const now = client.hubNow();
      const op: SarOperation = {
        id,
        name: o.name ?? `SAR at ${lat.toFixed(4)}, ${lon.toFixed(4)}`,
        area: { kind: 'circle', center: { lat, lon }, radius },
        status: 'announced',
        start: Math.round(now),
        end: Math.round(now + minutes * 60_000),
        issuedBy: ownerId,
      };
      let ended: (op: SarOperation) => void = () => {};
      const done = new Promise<SarOperation>((resolve) => (ended = resolve));
      if (o.wait) {
        client.on('SarOperation', (x) => {
          if (x.id !== id) return;
          process.stderr.write(`${x.id}: ${x.status}${x.coverage !== undefined ? `, coverage ${(x.coverage * 100).toFixed(1)}%` : ''}\n`);
          if (x.status === 'ended') ended(x);
        });
        await client.subscribe({ topics: ['SarOperation'] });
      }
      await client.publishSarOperation(op);
      process.stdout.write(`${id}\n`);
      if (o.wait) {
        const timeout = new Promise<null>((resolve) => setTimeout(() => resolve(null), minutes * 60_000 + 30_000).unref());
        const last = await Promise.race([done, timeout]);
        if (!last) throw new Error(`operation ${id} did not end within its window`);
      }
      return 0;
    } finally {
      await client.close();
    }
  },
});
