import type { GeoPoint } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { ConvoyService, type ConvoyServiceOptions } from '../services/convoy';
import { SarService, type SarServiceOptions } from '../services/sar';
import { HubBus } from './bus';
import { HubLeases } from './leases';
import { LiveHost } from './host';

// The convoy and SAR services as one client of the hub (`cam services --hub URL`): they hear operations,
// zones, plans and states through the hub and answer through it, exactly as a third party's service would.

export interface StartServicesOptions {
  url: string;
  ownerId?: string;
  name?: string;
  protocol?: 'json' | 'messagepack';
  convoy: ConvoyServiceOptions;
  sar: SarServiceOptions;
  /** Replan convoys formed by others (plans seen on the ConvoyPlan topic); default true. */
  adoptPlans?: boolean;
  /** Bearer token for a hub that authenticates (the CLI passes CAM_TOKEN). */
  accessToken?: string;
  /** Service loop period, ms (default 200). */
  periodMs?: number;
  /** TTL of the service leases, ms (default 5000): how soon another instance takes over from one that died. */
  leaseTtlMs?: number;
  log?: (message: string) => void;
}

export interface RunningServices {
  client: CamClient;
  convoy: ConvoyService;
  sar: SarService;
  bus: HubBus;
  leases: HubLeases;
  /** Flies the SAR units this process spawns. */
  units: LiveHost;
  close(options?: { removeUnits?: boolean }): Promise<void>;
}

export async function startServices(options: StartServicesOptions): Promise<RunningServices> {
  const ownerId = options.ownerId ?? 'cam-services';
  const log = options.log ?? ((m: string) => process.stderr.write(`cam services: ${m}\n`));
  const token = options.accessToken;
  const client = await CamClient.connect({
    url: options.url,
    ownerId,
    ownerKind: 'service',
    name: options.name ?? 'CAM services',
    protocol: options.protocol,
    ...(token ? { accessToken: () => token } : {}),
  });
  const origin: GeoPoint = client.world.origin;
  const units = await LiveHost.start({ client, ownerId, warn: log });
  // Several services processes may serve one hub: each operation and convoy is handled by the lease holder.
  const leases = new HubLeases(client, { ...(options.leaseTtlMs !== undefined ? { ttlMs: options.leaseTtlMs } : {}), log });
  const bus = new HubBus(client, ownerId, origin, units, log, leases);
  const convoy = new ConvoyService(bus, options.convoy);
  const sar = new SarService(bus, options.sar);
  leases.onGained((kind, id) => {
    if (kind === 'sar') guard(`operation ${id}`, () => sar.leaseGained(id));
  });
  const adopt = options.adoptPlans ?? true;

  const guard = (what: string, fn: () => void) => {
    try {
      fn();
    } catch (err) {
      log(`${what}: ${(err as Error).message}`);
    }
  };
  const offs = [
    client.on('AgentState', (s) => bus.saw(s)),
    client.on('AgentStateBatch', (b) => b.states.forEach((s) => bus.saw(s))),
    client.on('AgentRemoved', (r) => bus.forget(r.id)),
    client.on('NoFlyZone', (z) => guard(`zone ${z.id}`, () => convoy.onZone(z))),
    client.on('SarOperation', (op) => guard(`operation ${op.id}`, () => sar.onOperation(op))),
    client.on('ConvoyPlan', (plan) => {
      if (adopt) guard(`plan ${plan.id}`, () => convoy.manage(plan));
    }),
  ];
  const snapshot = await client.subscribe({ topics: ['AgentState', 'AgentRemoved', 'NoFlyZone', 'SarOperation', 'ConvoyPlan'], batched: true });
  for (const a of snapshot.agents) bus.saw(a.state);
  if (adopt) for (const plan of snapshot.convoys) guard(`plan ${plan.id}`, () => convoy.manage(plan));
  for (const zone of snapshot.zones) guard(`zone ${zone.id}`, () => convoy.onZone(zone));
  for (const op of snapshot.operations) guard(`operation ${op.id}`, () => sar.onOperation(op));

  const timer = setInterval(() => {
    guard('convoy tick', () => convoy.tick());
    guard('sar tick', () => sar.tick());
  }, options.periodMs ?? 200);

  return {
    client,
    convoy,
    sar,
    bus,
    leases,
    units,
    async close(closeOptions = {}) {
      clearInterval(timer);
      for (const off of offs) off();
      await leases.close();
      await units.stop(closeOptions.removeUnits ?? true);
      await client.close();
    },
  };
}
