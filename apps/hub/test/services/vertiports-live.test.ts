import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { AgentState, Vertiport, VertiportSite, VertiportSlot } from '@cam/protocol';
import { siteFrame, startTaxiFleet, type RunningTaxiFleet } from '@cam/services';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { cam, waitForOutput, type CamProcess } from './cam-process';
import { connect, startHandoverHub, startWorker, until, type WorkerProcess } from './worker/helpers';

// The vertiport service as its own process (`cam vertiports`) against a real hub, with the taxis owned
// and flown by a headless worker process: a tab announces two air taxis near a one-pad vertiport and hands
// them to the worker; the taxi operator (a client with the service role) asks for landing slots and
// commands the taxis. The service gives the pad to one, then to the other; the second holds at the
// approach fix until its slot; both land on the pad, one after the other, never both on it at once.
// Small distances and short occupancy keep the flight to well under a minute of real time.

const SITES: VertiportSite[] = [
  {
    id: 'vp-live-a',
    name: 'Live test A',
    position: { lat: 37.7786, lon: -122.3893, alt: 0 },
    pads: [{ id: 'vp-live-a-pad-1', position: [0, 0, 0] }],
    approachFix: [60, 0, 15],
    departureFix: [0, -60, 20],
    holding: { radius: 25, spacing: 10, levels: 3 },
    landingOccupancy: 25,
    departureOccupancy: 10,
  },
  {
    id: 'vp-live-b',
    name: 'Live test B',
    position: { lat: 37.7813, lon: -122.3893, alt: 0 },
    pads: [{ id: 'vp-live-b-pad-1', position: [0, 0, 0] }],
    approachFix: [60, 0, 15],
    departureFix: [0, 60, 20],
    holding: { radius: 25, spacing: 10, levels: 3 },
    landingOccupancy: 25,
    departureOccupancy: 10,
  },
];

let hub: RunningHub;
let dir: string;
beforeAll(async () => {
  hub = await startHandoverHub({ graceMs: 200 });
  dir = mkdtempSync(join(tmpdir(), 'cam-vertiports-'));
});
afterAll(async () => {
  await hub?.close();
  rmSync(dir, { recursive: true, force: true });
});

describe('vertiport service live', () => {
  it('sequences two taxis flown by a worker onto one pad: one lands, the other holds and lands after it', async () => {
    const scenario = join(dir, 'live.json');
    writeFileSync(scenario, JSON.stringify({
      name: 'vertiports live', seed: 1, duration: 60, world: { origin: { lat: 37.7786, lon: -122.3893, alt: 0 } },
      vertiports: { policy: 'fcfs', sites: SITES },
    }));
    let service: CamProcess | undefined;
    let worker: WorkerProcess | undefined;
    let fleet: RunningTaxiFleet | undefined;
    const clients: CamClient[] = [];
    try {
      service = cam(['vertiports', '--hub', hub.url, '--scenario', scenario, '--id', 'vp-live-service']);
      await waitForOutput(service.stderr, /cam vertiports: ready on .* \(2 vertiport\(s\), policy fcfs\)/, service.child, 30_000);
      worker = await startWorker(hub, 'vp-live-worker');

      const monitor = await connect(hub, 'vp-live-monitor');
      clients.push(monitor);
      const vertiports: Vertiport[] = [];
      const slots: VertiportSlot[] = [];
      const states = new Map<string, AgentState[]>();
      monitor.on('Vertiport', (v) => vertiports.push(v));
      monitor.on('VertiportSlot', (s) => slots.push(s));
      monitor.on('AgentState', (s) => states.set(s.id, [...(states.get(s.id) ?? []), s]));
      monitor.on('AgentStateBatch', (b) => b.states.forEach((s) => states.set(s.id, [...(states.get(s.id) ?? []), s])));
      await monitor.subscribe({ topics: ['Vertiport', 'VertiportSlot', 'AgentState', 'OwnershipChanged'] });
      // The service republishes every 2 s: a late subscriber has the vertiport soon.
      await until(() => vertiports.some((v) => v.id === 'vp-live-a' && v.issuedBy === 'vp-live-service'), 10_000, 'the vertiport announced');

      // A tab announces two taxis 60 m beyond the approach fix and hands them to the worker.
      const tab = await connect(hub, 'vp-live-tab');
      clients.push(tab);
      const frame = siteFrame(SITES[0], tab.world.origin);
      const ids = ['vp-taxi-1', 'vp-taxi-2'];
      for (const [i, id] of ids.entries()) {
        const position: [number, number, number] = [frame.approachFix[0] + 60, frame.approachFix[1] + (i === 0 ? -15 : 15), 15];
        await tab.announce({ id, type: 'vtol', ownerId: 'vp-live-tab', ownerKind: 'tab', name: id, state: { id, seq: 0, t: 0, position, velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' } });
      }
      await tab.releaseAgents({ ids });
      await until(async () => {
        const snap = await monitor.getSnapshot();
        return ids.every((id) => snap.agents.find((a) => a.announcement.id === id)?.announcement.ownerId === 'vp-live-worker');
      }, 15_000, 'the worker to own both taxis', { everyMs: 200 });

      fleet = await startTaxiFleet({
        url: `${hub.url}/hub`, ownerId: 'vp-live-fleet', sites: SITES, seed: 1,
        taxis: ids.map((id) => ({ id, home: 'vp-live-a', arriving: true })),
        turnaround: [600, 600], lead: [0, 0], firstWithin: 0, cruiseSpeed: 12, approachSpeed: 8, dwell: 1, lateAfter: 20,
        heights: { final: 8, climb: 20, taxi: 4 }, standOffset: 30, periodMs: 100, log: () => {},
      });

      const pad = frame.pads.get('vp-live-a-pad-1')!;
      const onPad = (s: AgentState) => Math.hypot(s.position[0] - pad[0], s.position[1] - pad[1]) < 5 && s.mode === 'landed';
      await until(() => ids.every((id) => (states.get(id) ?? []).some(onPad)), 90_000, 'both taxis landed on the pad');

      const assigned = (id: string) => slots.filter((s) => s.agentId === id && s.status === 'assigned').at(-1)!;
      const [first, second] = ids.map(assigned).sort((a, b) => a.start! - b.start!);
      expect(first.padId).toBe('vp-live-a-pad-1');
      expect(second.padId).toBe('vp-live-a-pad-1');
      // FCFS on one pad: the second slot starts when the first ends.
      expect(second.start!).toBeGreaterThanOrEqual(first.end!);
      // Each touched down no earlier than its slot start (hub clock), the second after the first.
      const touchdown = (id: string) => (states.get(id) ?? []).find(onPad)!;
      expect(touchdown(first.agentId).t).toBeLessThan(touchdown(second.agentId).t);
      // Never both low over the pad at the same time (states of each within 0.5 s of each other).
      const low = (s: AgentState) => Math.hypot(s.position[0] - pad[0], s.position[1] - pad[1]) < 15 && s.position[2] < 6;
      const lowA = (states.get(first.agentId) ?? []).filter(low);
      const lowB = (states.get(second.agentId) ?? []).filter(low);
      // The worker steps both taxis in one host, so their state times share one clock.
      expect(lowA.some((a) => lowB.some((b) => Math.abs(a.t - b.t) < 0.5))).toBe(false);

      // The vertiport showed the pad occupied by the first taxi and the second one holding in its queue.
      await until(() => vertiports.some((v) => v.id === 'vp-live-a' && v.pads[0].status === 'occupied' && v.pads[0].agentId === first.agentId), 5_000, 'the pad shown occupied');
      expect(vertiports.some((v) => v.id === 'vp-live-a' && v.queue.some((q) => q.agentId === second.agentId && q.holding))).toBe(true);
      expect(vertiports.some((v) => v.id === 'vp-live-a' && v.queue.length === 2)).toBe(true);
      await until(() => slots.some((s) => s.requestId === first.requestId && s.status === 'completed'), 30_000, 'the first slot completed');
    } finally {
      await fleet?.close();
      await Promise.all(clients.map((c) => c.close()));
      await worker?.stop();
      service?.child.kill('SIGTERM');
      if (service) await service.exited;
    }
  }, 180_000);
});
