import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { runScenario } from '../src/runner/inprocess';
import { loadScenario } from '../src/scenario/load';

const demo = fileURLToPath(new URL('../../../scenarios/oracle-park-sar.json', import.meta.url));

describe('the Oracle Park demo, headless in one process', () => {
  it('replans around the SAR zone with no intrusion, keeps separation and cohesion, covers the area, deterministically', async () => {
    const scenario = await loadScenario(demo);
    expect(scenario.convoys[0].members.length).toBeGreaterThanOrEqual(6);
    expect(scenario.services.sar.units.length).toBeGreaterThanOrEqual(4);
    const first = runScenario(scenario);
    const { report } = first;
    const convoy = report.convoys[0];

    // The convoy replanned around the operation's zone and arrived.
    const rerouted = convoy.route.replans.find((p) => p.status === 'rerouted');
    expect(rerouted?.avoiding).toEqual(['sar-oracle-park']);
    expect(convoy.status).toBe('arrived');
    expect(convoy.route.arrivedAt).not.toBeNull();
    expect(convoy.route.delay!).toBeLessThan(60);

    // No agent outside the operation entered the zone; the convoy kept clear of its edge.
    expect(report.intrusions).toEqual({ count: 0, seconds: 0 });
    expect(report.zones[0].minClearance!).toBeGreaterThan(0);
    expect(report.zones[0].exempt).toEqual(['sar-1', 'sar-2', 'sar-3', 'sar-4']);

    // Separation: within the convoy at least its minSeparation, and no loss between any two agents.
    expect(convoy.minSeparation!.value).toBeGreaterThanOrEqual(convoy.params.minSeparation);
    expect(report.separation.min.value).toBeGreaterThanOrEqual(report.separation.threshold);
    expect(report.separation.lossSamples).toBe(0);

    // A bounded, aligned convoy throughout: never wider than 300 m, and aligned while cruising.
    expect(convoy.cohesion!.max).toBeLessThan(300);
    expect(convoy.polarisation!.p50).toBeGreaterThan(0.95);

    // The SAR operation covered its area.
    expect(report.sar).toHaveLength(1);
    expect(report.sar[0].coverage).toBeGreaterThanOrEqual(0.99);
    expect(report.sar[0].endReason).not.toBe('window');

    // Determinism: a second run gives the same report, byte for byte.
    const second = runScenario(scenario);
    expect(JSON.stringify(second.report)).toBe(JSON.stringify(report));
  });
});
