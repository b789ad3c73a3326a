import { describe, expect, it } from 'vitest';
import { runScenario } from '../src/runner/inprocess';
import { parseScenario } from '../src/scenario/load';
import { convoyComms } from '../src/scenario/schema';

// The communication model through the headless runner: the scenario's and the convoy's `comms`
// reach the plan, and the report says what the links did.

const base = {
  name: 'links',
  seed: 4,
  duration: 40,
  world: { origin: { lat: 37.7786, lon: -122.3893 } },
  agents: [0, 1, 2, 3].map((i) => ({ id: `t${i}`, type: 'vtol', position: [-80 * i, 40 * (i % 2), 300], velocity: [35, 0, 0], mode: 'hold' })),
  convoys: [{ id: 'c', leader: 't0', members: ['t0', 't1', 't2', 't3'], route: [[0, 0, 300], [4000, 0, 300]], speed: 35 }],
};

const run = (extra: Record<string, unknown>) => runScenario(parseScenario(JSON.stringify({ ...base, ...extra }), 'links.json')).report;

describe('runner with a communication model', () => {
  it('reports the delivered fraction and the age of the neighbour states used, per convoy', () => {
    const report = run({ comms: { delay: 0.2, loss: { kind: 'gilbert-elliott', p: 0.05, r: 0.5 } } });
    const links = report.convoys[0].links!;
    // 4 members: 12 links, one state per 20 ms step each for 40 s
    expect(links.sent).toBe(12 * 2000);
    expect(links.deliveredFraction!).toBeGreaterThan(0.89);
    expect(links.deliveredFraction!).toBeLessThan(0.93);
    expect(links.meanAge).toBeGreaterThan(0.2);
    expect(links.meanAge).toBeLessThan(0.25);
    expect(links.p95Age).toBeGreaterThanOrEqual(links.meanAge);
    expect(links.p95Age).toBeLessThan(0.3);
    expect(report.convoys[0].comms).toEqual({ delay: 0.2, loss: { kind: 'gilbert-elliott', p: 0.05, r: 0.5 }, seed: 4 });
    expect(run({ comms: { delay: 0.2, loss: { kind: 'gilbert-elliott', p: 0.05, r: 0.5 } } })).toEqual(report);
  });

  it('a zero model reports perfect links and flies exactly as no model', () => {
    const plain = run({});
    const zero = run({ comms: { delay: 0, loss: { kind: 'independent', p: 0 } } });
    expect(plain.convoys[0].links).toBeNull();
    expect(zero.convoys[0].links).toBeNull();
    expect({ ...zero.convoys[0], comms: null }).toEqual(plain.convoys[0]);
  });

  it("merges the scenario's, the convoy's and each type's fields", () => {
    const s = parseScenario(JSON.stringify({
      ...base,
      comms: { delay: 0.5, rate: 10, byType: { vtol: { delay: 0.3 } } },
      convoys: [{ ...base.convoys[0], comms: { rate: 5, loss: { kind: 'independent', p: 0.1 }, byType: { vtol: { jitter: 0.1 } } } }],
    }), 'm.json');
    expect(convoyComms(s, s.convoys[0])).toEqual({ delay: 0.5, rate: 5, loss: { kind: 'independent', p: 0.1 }, seed: 4, byType: { vtol: { delay: 0.3, jitter: 0.1 } } });
    expect(convoyComms(s, { comms: undefined })).toMatchObject({ seed: 4 });
    expect(convoyComms({ seed: 1 }, {})).toBeUndefined();
  });

  it('names a bad comms field in the scenario file', () => {
    expect(() => parseScenario(JSON.stringify({ ...base, comms: { loss: { kind: 'gilbert-elliott', p: 2, r: 0.5 } } }), 'bad.json')).toThrow(/comms\.loss\.p/);
    expect(() => parseScenario(JSON.stringify({ ...base, comms: { latency: 1 } }), 'bad.json')).toThrow(/latency/);
  });
});
