import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { loadScenario, runScenario } from '../src/index';

// scenarios/storm-cell.json headless: a storm cell drifts across the convoy's route in a gusty wind.
// Closing where the cell will be at the predicted encounter gives one reroute and no intrusion; the
// naive baseline (closing where the cell is, moved every 5 s) keeps replanning and is caught inside.

const file = fileURLToPath(new URL('../../../scenarios/storm-cell.json', import.meta.url));

describe('storm cell across the convoy route', () => {
  it('predicted avoidance: one reroute, zero intrusions into the moving cell; the naive baseline intrudes', async () => {
    const scenario = await loadScenario(file);
    const { report } = runScenario(scenario);
    const w = report.weather!;
    expect(w.cells).toHaveLength(1);
    expect(w.cells[0]).toMatchObject({ id: 'storm-1', publishedAt: 20, liftedAt: 220 });
    expect(w.cells[0].encounterAt).toBeGreaterThan(60);
    expect(w.intrusions).toBe(0);
    expect(w.minClearance).toBeGreaterThan(50);
    expect(w.reroutes).toHaveLength(1);
    expect(w.reroutes[0]).toMatchObject({ convoyId: 'convoy-1', t: 20, avoiding: ['hazard-storm-1'] });
    const convoy = report.convoys[0];
    expect(convoy.route.arrivedAt).not.toBeNull();
    expect(convoy.route.extraDistance).toBeGreaterThan(100);
    expect(report.intrusions.count).toBe(0);
    // the same scenario gives the same report (wind and gusts included)
    expect(runScenario(scenario).report).toEqual(report);

    const naive = runScenario({ ...scenario, weather: { ...scenario.weather!, predict: false } }).report.weather!;
    expect(naive.intrusions).toBeGreaterThan(0);
    expect(naive.minClearance).toBeLessThan(0);
    expect(naive.reroutes.length).toBeGreaterThan(3);
  });

  it('the wind moves the traffic: without it the same run differs', async () => {
    const scenario = await loadScenario(file);
    const still = runScenario({ ...scenario, weather: { ...scenario.weather!, wind: undefined } }).report;
    const windy = runScenario(scenario).report;
    expect(still.convoys[0].route.leaderFlown).not.toEqual(windy.convoys[0].route.leaderFlown);
    expect(still.weather!.intrusions).toBe(0);
  });
});
