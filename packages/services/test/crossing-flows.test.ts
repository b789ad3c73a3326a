import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { loadScenario, runScenario, type Scenario } from '../src/index';

// scenarios/crossing-flows.json headless: two flows of 20 quadrotors crossing at 90 degrees. Without
// resolution every second northbound drone loses separation with an eastbound one; with the conflict
// service's MVP resolution nobody does, at the cost of small detours, and everyone is back on route.

const file = fileURLToPath(new URL('../../../scenarios/crossing-flows.json', import.meta.url));

function withResolve(s: Scenario, resolve: 'off' | 'horizontal' | 'vertical' | 'both'): Scenario {
  return { ...s, services: { ...s.services, conflicts: { ...s.services.conflicts!, resolve } } };
}

describe('crossing flows', () => {
  it('without resolution: the 10 timed pairs lose separation; with MVP: no loss, small detours, all resumed', async () => {
    const scenario = await loadScenario(file);
    expect(scenario.agents).toHaveLength(40);
    expect(scenario.services.conflicts?.resolve).toBe('horizontal');

    const off = runScenario(withResolve(scenario, 'off')).report.conflicts!;
    expect(off.lossPairs).toBe(10);
    expect(off.lossEvents).toBe(10);
    expect(off.closestLoss).toBeLessThan(15);
    expect(off.service.resolutionCommands).toBe(0);
    expect(off.service.advisories).toBeGreaterThan(10);
    expect(Math.abs(off.distance.extra)).toBeLessThan(1);

    const on = runScenario(scenario).report.conflicts!;
    expect(on.lossPairs).toBe(0);
    expect(on.lossSeconds).toBe(0);
    expect(on.closestLoss).toBeNull();
    expect(on.conflictPairs).toBeGreaterThanOrEqual(10);
    expect(on.service.resolutionCommands).toBeGreaterThanOrEqual(20);
    // every agent that manoeuvred was sent back to its route
    expect(on.service.resumeCommands).toBeGreaterThanOrEqual(on.service.resolvedAgents);
    expect(on.distance.extra).toBeGreaterThan(1);
    expect(on.distance.extra).toBeLessThan(200);
    expect(on.distance.routed).toBe(40);

    // deterministic: the same scenario gives the same figures
    expect(runScenario(scenario).report.conflicts).toEqual(on);
  });

  it('vertical resolution also keeps every pair separated', async () => {
    const v = runScenario(withResolve(await loadScenario(file), 'vertical')).report.conflicts!;
    expect(v.lossPairs).toBe(0);
    expect(v.service.resolvedAgents).toBeGreaterThanOrEqual(10);
  });
});
