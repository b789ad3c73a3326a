// Two services processes on one hub (as `npm start`'s embedded services plus `cam run ... --hub`):
// the lease of a SAR operation lets exactly one of them fly search tracks, and the other takes the
// operation over when the holder dies (stops renewing).
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { AgentCommand, SarOperation } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { startServices, type RunningServices } from '@cam/services';
import type { RunningHub } from '../../src/server';
import { startCamHub, until } from '../cam/helpers';

const SAR = { swath: 40, overlap: 0.2, altitude: 60, altitudeStep: 10, speed: 12, units: [], spawn: { count: 2 }, zoneMargin: 0, floor: 0, ceiling: 1000, reportEvery: 1 };

describe('service leases', () => {
  let hub: RunningHub;
  let observer: CamClient;
  const services: RunningServices[] = [];
  const commands: AgentCommand[] = [];
  const operations: SarOperation[] = [];

  beforeAll(async () => {
    hub = await startCamHub();
    const url = `${hub.url}/hub`;
    for (const ownerId of ['svc-embedded', 'svc-scenario']) {
      services.push(await startServices({ url, ownerId, convoy: { buffer: 150 }, sar: SAR, leaseTtlMs: 1_000, log: () => {} }));
    }
    observer = await CamClient.connect({ url, ownerId: 'operator-1', ownerKind: 'external' });
    observer.on('AgentCommand', (c) => commands.push(c));
    observer.on('SarOperation', (op) => operations.push(op));
    await observer.subscribe({ topics: ['AgentCommand', 'SarOperation'] });
  }, 30_000);

  afterAll(async () => {
    await observer?.close();
    for (const s of services) await s.close().catch(() => {});
    await hub?.close();
  });

  const searchersOf = (opId: string) => new Set(commands.filter((c) => c.commandId?.startsWith(`${opId}:search:`)).map((c) => c.issuedBy));

  it('only the lease holder flies search tracks; the other takes over when the holder dies', async () => {
    const area = { kind: 'circle' as const, center: { lat: 37.7786, lon: -122.3893 }, radius: 120 };
    await observer.publishSarOperation({ id: 'op-lease', name: 'lease test', area, status: 'announced', issuedBy: 'operator-1' });
    const active = await until(() => operations.find((o) => o.id === 'op-lease' && o.status === 'active'), 10_000, 'the operation to become active');
    const winner = services.find((s) => s.bus.ownerId === active.issuedBy)!;
    const other = services.find((s) => s !== winner)!;
    await until(() => searchersOf('op-lease').size > 0, 5_000, 'search tracks');
    // The other one asked too, and keeps asking every third of the TTL: several answers, all no.
    const asked = other.leases.answers;
    await until(() => other.leases.answers >= asked + 3, 5_000, 'three more lease requests of the other service');
    expect([...searchersOf('op-lease')]).toEqual([winner.bus.ownerId]);
    expect(other.sar.operations).toEqual([]);
    expect(other.leases.holds('sar', 'op-lease')).toBe(false);

    // The holder dies: its connection drops without releasing anything, so its lease runs out.
    await winner.client.close();
    await until(() => searchersOf('op-lease').has(other.bus.ownerId), 10_000, 'the other service to take the operation over');
    expect(other.leases.holds('sar', 'op-lease')).toBe(true);
    expect(other.sar.operations.map((o) => o.id)).toEqual(['op-lease']);
  });
});
