import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { GilbertElliott, Rng } from '@cam/sim';
import { aggregate, burstLoss, caseComms, extraCases, sameCase, studyScenario, type StudyRun } from '../src/runner/studies/convoyComms';
import { loadScenario } from '../src/scenario/load';

const demo = fileURLToPath(new URL('../../../scenarios/oracle-park-sar.json', import.meta.url));

describe('the convoy-communication study', () => {
  it('sets coupling and links, and moves only the convoy members, by the seed', async () => {
    const base = await loadScenario(demo);
    const s = studyScenario(base, { coupling: 'sum', delay: 0.5, loss: 0.1, rate: 10 }, 3);
    expect(s.seed).toBe(3);
    expect(s.convoys[0].params).toMatchObject({ coupling: 'sum', beta: 1 });
    expect(s.comms).toEqual({ rate: 10, delay: 0.5, loss: { kind: 'independent', p: 0.1 } });
    expect(studyScenario(base, { coupling: 'mean', delay: 0, loss: 0, rate: null }, 3).comms).toBeUndefined();
    const moved = s.agents.filter((a, i) => JSON.stringify(a.position) !== JSON.stringify(base.agents[i].position)).map((a) => a.id);
    expect(moved).toEqual(base.convoys[0].members);
    for (const [i, a] of s.agents.entries()) {
      const p = a.position as number[];
      const q = base.agents[i].position as number[];
      expect(Math.abs(p[0] - q[0])).toBeLessThanOrEqual(15);
      expect(p[2]).toBe(q[2]);
    }
    expect(studyScenario(base, { coupling: 'sum', delay: 0.5, loss: 0.1, rate: 10 }, 3)).toEqual(s);
  });

  it('aggregates one case over seeds: mean and range', () => {
    const run = (seed: number, minSeparation: number): StudyRun => ({ coupling: 'mean', delay: 1, loss: 0, rate: 10, seed, minSeparation, cohesionMean: 0, cohesionMax: 0, polarisationMean: 1, polarisationMin: 1, arrived: true, deliveredFraction: 1, meanAge: 1 });
    const runs = [run(1, 40), run(2, 50), { ...run(3, 0), delay: 2 }];
    expect(aggregate(runs, 'minSeparation', { coupling: 'mean', delay: 1, loss: 0, rate: 10 })).toEqual({ mean: 45, low: 40, high: 50 });
  });

  it('bursts keep the mean loss of the independent case; range and jitter reach the links', () => {
    for (const loss of [0.1, 0.3]) {
      for (const burst of [5, 20]) {
        const ge = burstLoss(loss, burst);
        expect(ge.p / (ge.p + ge.r)).toBeCloseTo(loss, 12);
        expect(1 / ge.r).toBeCloseTo(burst, 12);
        // and a chain with those numbers loses that much
        const chain = new GilbertElliott(ge.p, ge.r);
        const rng = new Rng(burst);
        let lost = 0;
        for (let k = 0; k < 200_000; k++) if (chain.lost(rng)) lost++;
        expect(Math.abs(lost / 200_000 - loss)).toBeLessThan(0.02);
      }
    }
    expect(caseComms({ coupling: 'mean', delay: 1, loss: 0.3, rate: 10, burst: 20 })).toEqual({ rate: 10, delay: 1, loss: { kind: 'gilbert-elliott', p: 0.3 / 20 / 0.7, r: 0.05 } });
    expect(caseComms({ coupling: 'mean', delay: 0, loss: 0.3, rate: 10, burst: 1 })).toEqual({ rate: 10, loss: { kind: 'independent', p: 0.3 } });
    expect(caseComms({ coupling: 'sum', delay: 0.5, loss: 0, rate: 10, range: 150 })).toEqual({ rate: 10, delay: 0.5, range: 150 });
    expect(caseComms({ coupling: 'sum', delay: 0, loss: 0, rate: 10, jitter: 2 })).toEqual({ rate: 10, jitter: 2 });
    // a case without a field is the same as one with its default, and no two extra cases are alike
    expect(sameCase({ coupling: 'sum', delay: 0, loss: 0.1, rate: 10 }, { coupling: 'sum', delay: 0, loss: 0.1, rate: 10, burst: 1, jitter: 0 })).toBe(true);
    const extra = extraCases(10);
    expect(extra.filter((a, i) => extra.some((b, j) => j !== i && sameCase(a, b)))).toEqual([]);
  });
});
