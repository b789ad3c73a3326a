import { describe, expect, it } from 'vitest';
import type { AgentState, ConvoyPlan, SarOperation } from '@cam/protocol';
import { readHub, ratesSince } from '../src/metrics/hubRates';
import { convoyFigures } from '../src/metrics/convoyMetrics';
import { messageTotals, rates, sumMetric } from '../src/metrics/prometheus';
import { RingSeries } from '../src/metrics/ring';
import { aligned, MetricsSeries } from '../src/metrics/series';

const s = (id: string, p: [number, number, number], v: [number, number, number]): AgentState => ({ id, seq: 0, t: 0, position: p, velocity: v, attitude: [0, 0, 0], mode: 'waypoint' });

describe('RingSeries', () => {
  it('keeps the newest points in order and drops the oldest', () => {
    const r = new RingSeries(3);
    for (let i = 0; i < 5; i++) r.push(i, i * 10);
    expect(r.arrays()).toEqual([[2, 3, 4], [20, 30, 40]]);
    expect(r.arrays(3)).toEqual([[2, 3], [20, 30]]);
    expect(() => new RingSeries(1)).toThrow(/capacity: must be an integer >= 2, got 1/);
  });

  it('aligns series onto one x axis with gaps', () => {
    const a = new RingSeries(4);
    const b = new RingSeries(4);
    a.push(1, 10);
    a.push(2, 20);
    b.push(2, 5);
    b.push(3, 6);
    expect(aligned([a, b])).toEqual([[1, 2, 3], [10, 20, null], [null, 5, 6]]);
  });
});

describe('convoyFigures', () => {
  const plan = { id: 'c', leaderId: 'a', members: ['a', 'b', 'c', 'gone'] } as ConvoyPlan;
  it('gives the diameter, the polarisation of moving members and the closest pair', () => {
    const byId = new Map([
      ['a', s('a', [0, 0, 0], [10, 0, 0])],
      ['b', s('b', [30, 40, 0], [0, 10, 0])],
      ['c', s('c', [6, 8, 0], [0, 0, 0.1])], // too slow to count for alignment
    ]);
    const f = convoyFigures(plan, byId)!;
    expect(f.cohesion).toBe(50);
    expect(f.minSeparation).toBe(10);
    expect(f.polarisation).toBeCloseTo(Math.SQRT2 / 2, 12);
    expect(convoyFigures(plan, new Map())).toBeUndefined();
  });
});

describe('Prometheus text', () => {
  const text = [
    '# HELP cam_messages_in_total Messages received',
    '# TYPE cam_messages_in_total counter',
    'cam_messages_in_total{topic="AgentState"} 120',
    'cam_messages_in_total{topic="AgentStateBatch"} 3',
    'cam_messages_out_total{topic="AgentState"} 480',
    'cam_messages_in_totalx 99',
    '',
  ].join('\n');
  it('sums every label set of a counter and ignores look-alike names', () => {
    expect(sumMetric(text, 'cam_messages_in_total')).toBe(123);
    expect(sumMetric(text, 'cam_nothing')).toBeUndefined();
    expect(messageTotals(text)).toEqual({ in: 123, out: 480 });
    expect(messageTotals('up 1\n')).toBeUndefined();
  });
  it('turns two readings into rates, and a counter reset into zero', () => {
    expect(rates({ in: 100, out: 200 }, { in: 120, out: 260 }, 2)).toEqual({ in: 10, out: 30 });
    expect(rates({ in: 100, out: 200 }, { in: 5, out: 260 }, 2)).toEqual({ in: 0, out: 30 });
  });
});

describe('readHub', () => {
  const answer = (status: number, body = '') => (async () => new Response(body, { status })) as unknown as typeof fetch;
  it('reads the counters and turns two readings into rates', async () => {
    const first = await readHub('/metrics', answer(200, 'cam_messages_in_total{topic="AgentState"} 10\ncam_messages_out_total{topic="AgentState"} 40\n'), () => 1000);
    const second = await readHub('/metrics', answer(200, 'cam_messages_in_total{topic="AgentState"} 30\ncam_messages_out_total{topic="AgentState"} 100\n'), () => 3000);
    expect(first.ok && second.ok).toBe(true);
    if (!first.ok || !second.ok) return;
    expect(ratesSince(undefined, first)).toBeUndefined();
    expect(ratesSince(first, second)).toEqual({ in: 10, out: 30 });
  });
  it('says why it cannot read them: a token-guarded hub, another error, no counters', async () => {
    expect(await readHub('/metrics', answer(401))).toEqual({ ok: false, reason: expect.stringContaining('CAM_METRICS_TOKEN') });
    expect(await readHub('/metrics', answer(500))).toEqual({ ok: false, reason: "cannot read the hub's /metrics: HTTP 500" });
    expect(await readHub('/metrics', answer(200, 'up 1\n'))).toEqual({ ok: false, reason: expect.stringContaining('no cam_messages') });
  });
});

describe('MetricsSeries', () => {
  it('samples convoys until they arrive, and SAR coverage once an operation is active', () => {
    const series = new MetricsSeries(16);
    const byId = new Map([['a', s('a', [0, 0, 0], [1, 0, 0])], ['b', s('b', [3, 4, 0], [1, 0, 0])]]);
    const plan = { id: 'c', leaderId: 'a', members: ['a', 'b'], status: 'active' } as unknown as ConvoyPlan;
    const op = { id: 'op', name: 'Op', status: 'active', coverage: 0.25 } as unknown as SarOperation;
    series.sample(1, byId, [plan], [op, { ...op, id: 'x', name: 'X', status: 'announced' }]);
    series.sample(2, byId, [{ ...plan, status: 'arrived' } as ConvoyPlan], []);
    expect(series.get('cohesion', 'c')!.arrays()).toEqual([[1], [5]]);
    expect(series.get('polarisation', 'c')!.arrays()).toEqual([[1], [1]]);
    expect(series.names('coverage')).toEqual(['Op']);
  });
});
