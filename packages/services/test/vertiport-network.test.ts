import { describe, expect, it } from 'vitest';
import { loadScenario } from '../src/scenario/load';
import { runScenario } from '../src/runner/inprocess';
import type { VertiportRunFigures } from '../src/vertiports/run';

// scenarios/vertiport-network.json headless (30 simulated minutes, 20 taxis, three vertiports), once per
// policy on the same seeded demand: every pad is shared without a conflict, the taxis keep flying trips,
// and rolling-horizon sequencing delays slots no more than first-come-first-served on average.

describe('vertiport network scenario', () => {
  it('flies the seeded demand with 0 pad conflicts under both policies, rolling horizon no worse than FCFS', async () => {
    const scenario = await loadScenario('scenarios/vertiport-network.json');
    const run = (policy: 'fcfs' | 'rolling-horizon'): VertiportRunFigures => {
      const { report } = runScenario({ ...scenario, vertiports: { ...scenario.vertiports!, policy } });
      expect(report.warnings, policy).toEqual([]);
      return report.vertiports!;
    };
    const fcfs = run('fcfs');
    const rh = run('rolling-horizon');
    for (const figures of [fcfs, rh]) {
      expect(figures.taxis).toBe(20);
      expect(figures.vertiports.map((v) => v.id)).toEqual(['vp-oracle-park', 'vp-ferry-building', 'vp-mission-bay']);
      expect(figures.totals.padConflicts).toBe(0);
      for (const v of figures.vertiports) {
        expect(v.padConflicts, v.id).toBe(0);
        expect(v.scheduleOverlaps, v.id).toBe(0);
        expect(v.landings, v.id).toBeGreaterThan(5);
        expect(v.departures, v.id).toBeGreaterThan(5);
        expect(v.padUtilisation).toBeGreaterThan(0);
        expect(v.padUtilisation).toBeLessThanOrEqual(1);
        expect(v.slotDelay.p95).toBeLessThanOrEqual(v.slotDelay.max);
        expect(v.slotDelay.mean).toBeLessThanOrEqual(v.slotDelay.max);
        expect(v.longestQueue).toBeGreaterThan(0);
      }
      // Every taxi flies several trips in 30 minutes.
      expect(figures.totals.landings).toBeGreaterThan(40);
      expect(figures.totals.departures).toBeGreaterThanOrEqual(figures.totals.landings);
    }
    expect(rh.policy).toBe('rolling-horizon');
    expect(rh.totals.slotDelay.mean).toBeLessThanOrEqual(fcfs.totals.slotDelay.mean);
  });
});
