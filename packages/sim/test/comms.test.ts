import type { AgentState, ConvoyComms, Vec3 } from '@cam/protocol';
import { describe, expect, it } from 'vitest';
import { AgentHost } from '../src/agentHost';
import { GilbertElliott, Link, resolveComms } from '../src/comms';
import { type ConvoyGains, DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { convoyRhs } from '../src/convoyRhs';
import { Rng } from '../src/rng';

const NO_L: ConvoyGains = { kLeader: 0, kFollow: 0, kSpacing: 0, kAltitude: 0, kCohesion: 0, kRepulsion: 0, repulsionRange: 0, kClosing: 0 };
const DT = 0.02;

/** Loss fraction and mean burst length (consecutive losses) of a 0/1 trace. */
function traceFigures(trace: boolean[]): { loss: number; burst: number } {
  let lost = 0;
  let bursts = 0;
  for (let k = 0; k < trace.length; k++) {
    if (!trace[k]) continue;
    lost++;
    if (k === 0 || !trace[k - 1]) bursts++;
  }
  return { loss: lost / trace.length, burst: lost / bursts };
}

function geTrace(seed: number, packets: number, p = 0.05, r = 0.5): boolean[] {
  const ge = new GilbertElliott(p, r);
  const rng = new Rng(seed);
  return Array.from({ length: packets }, () => ge.lost(rng));
}

describe('loss models', () => {
  it('Gilbert-Elliott p = 0.05, r = 0.5 over 100,000 packets: loss 0.0909 +- 0.005, mean burst 2.0 +- 0.1', () => {
    for (const seed of [1, 2, 3]) {
      const { loss, burst } = traceFigures(geTrace(seed, 100_000));
      expect(Math.abs(loss - 0.05 / 0.55)).toBeLessThan(0.005);
      expect(Math.abs(burst - 2)).toBeLessThan(0.1);
    }
  });

  it('the same seed gives the same trace, another seed another', () => {
    expect(geTrace(7, 5_000)).toEqual(geTrace(7, 5_000));
    expect(geTrace(8, 5_000)).not.toEqual(geTrace(7, 5_000));
  });

  it('a link drops what the model says: independent 10% and Gilbert-Elliott through Link', () => {
    for (const [loss, expected] of [[{ kind: 'independent', p: 0.1 }, 0.1], [{ kind: 'gilbert-elliott', p: 0.05, r: 0.5 }, 0.0909]] as const) {
      const model = resolveComms({ loss }, 'vtol', DT)!;
      const link = new Link(model, 99);
      const src = new Float64Array(6);
      for (let t = 0; t < 100_000; t++) link.step(t, DT, src, 0, 0);
      expect(link.sent).toBe(100_000);
      expect(Math.abs(1 - link.delivered / link.sent - expected)).toBeLessThan(0.005);
    }
  });
});

describe('a link', () => {
  const src = (t: number) => new Float64Array([t, 0, 0, 1, 0, 0]);

  it('delivers after the delay, the newest first-sent state winning over jitter', () => {
    const link = new Link(resolveComms({ delay: 0.2 }, 'vtol', DT)!, 1);
    for (let t = 0; t < 30; t++) {
      link.step(t, DT, src(t), 0, 0);
      if (t < 10) expect(link.latest).toBeNull();
      else expect(link.latest!.state[0]).toBe(t - 10);
    }
    const jittery = new Link(resolveComms({ delay: 0.1, jitter: 0.3 }, 'vtol', DT)!, 2);
    let last = -1;
    for (let t = 0; t < 500; t++) {
      jittery.step(t, DT, src(t), 0, 0);
      const p = jittery.latest;
      if (!p) continue;
      const age = t - p.sent;
      expect(age).toBeGreaterThanOrEqual(5);
      expect(age).toBeLessThanOrEqual(20);
      expect(p.sent).toBeGreaterThanOrEqual(last); // never goes back to an older state
      last = p.sent;
    }
  });

  it('sends at most `rate` states per second and nothing beyond `range`', () => {
    const limited = new Link(resolveComms({ rate: 5 }, 'vtol', DT)!, 3);
    for (let t = 0; t < 100; t++) limited.step(t, DT, src(t), 0, 0);
    expect(limited.sent).toBe(10);
    expect(limited.latest!.state[0]).toBe(90);
    const far = new Link(resolveComms({ range: 150 }, 'vtol', DT)!, 4);
    for (let t = 0; t < 50; t++) far.step(t, DT, src(t), 0, t < 25 ? 100 : 200);
    expect(far.delivered).toBe(25);
    expect(far.latest!.state[0]).toBe(24);
  });

  it('adds Gaussian noise of the given standard deviation', () => {
    const link = new Link(resolveComms({ noise: { position: 2, velocity: 0.5 } }, 'vtol', DT)!, 5);
    const xs: number[] = [];
    const vs: number[] = [];
    for (let t = 0; t < 20_000; t++) {
      link.step(t, DT, new Float64Array(6), 0, 0);
      xs.push(link.latest!.state[0]);
      vs.push(link.latest!.state[4]);
    }
    const sd = (a: number[]) => Math.sqrt(a.reduce((s, x) => s + x * x, 0) / a.length);
    expect(sd(xs)).toBeCloseTo(2, 1);
    expect(sd(vs)).toBeCloseTo(0.5, 1);
  });

  it('takes the receiving type over the convoy-wide fields', () => {
    const comms: ConvoyComms = { delay: 0.5, byType: { quadrotor: { delay: 0.1, rate: 10 } } };
    expect(resolveComms(comms, 'vtol', DT)).toMatchObject({ delay: 0.5, every: 1 });
    expect(resolveComms(comms, 'quadrotor', DT)).toMatchObject({ delay: 0.1, every: 5 });
    expect(resolveComms({ delay: 0, loss: { kind: 'independent', p: 0 }, seed: 4 }, 'vtol', DT)).toBeNull();
  });
});

/** A convoy of vtols on one host, every l_i term off, coupling sum. */
function convoyHost(comms: ConvoyComms | undefined, n = 6, seed = 41): { host: AgentHost; ids: string[] } {
  const host = new AgentHost({ convoyGains: NO_L });
  const rng = new Rng(seed);
  const ids = Array.from({ length: n }, (_, i) => `m${i}`);
  ids.forEach((id) => host.spawn({ id, type: 'vtol', position: [rng.range(0, 200), rng.range(0, 200), 150], velocity: [rng.range(5, 20), rng.range(-5, 5), 0] }));
  const route: Vec3[] = [[0, 0, 150], [1e5, 0, 150]];
  host.setConvoy({ id: 'c', leaderId: ids[0], members: ids, nominalRoute: route, route, revision: 0, params: { ...DEFAULT_CONVOY_PARAMS, coupling: 'sum' }, speed: 40, status: 'enroute', comms });
  for (const id of ids) host.command(id, { kind: 'convoy', convoyId: 'c' });
  return { host, ids };
}

describe('AgentHost through the links', () => {
  it("with a 0.2 s delay an agent's acceleration is convoyRhs on the neighbours' states 0.2 s old", () => {
    const { host, ids } = convoyHost({ delay: 0.2 });
    const n = ids.length;
    const history: AgentState[][] = [];
    const lag = 10;
    let checked = 0;
    for (let t = 0; t < 80; t++) {
      const now = ids.map((id) => host.state(id)!);
      history.push(now);
      host.step();
      if (t < lag) continue;
      const old = history[t - lag];
      for (let i = 1; i < n; i++) {
        const positions = ids.map((_, j) => (j === i ? now[j] : old[j]).position);
        const velocities = ids.map((_, j) => (j === i ? now[j] : old[j]).velocity);
        const zeta = ids.map((_, r) => ids.map((_, c) => (r === i && c !== i ? 1 : 0)));
        const ref = convoyRhs({ positions, velocities, beta: 1, sigma: 250, zeta })[i];
        const a = host.convoyCommand(ids[i])!;
        const err = Math.hypot(a[0] - ref[0], a[1] - ref[1], a[2] - ref[2]);
        expect(err).toBeLessThanOrEqual(1e-9 * Math.max(Math.hypot(...ref), 1e-3));
        checked++;
      }
    }
    expect(checked).toBe(70 * (n - 1));
    const stats = host.linkStats('c')!;
    expect(stats.delivered / stats.sent).toBeGreaterThan(0.85); // the last 10 states of each link are in flight
    expect(stats.meanAge).toBeCloseTo(0.2, 9);
    expect(stats.p95Age).toBeCloseTo(0.2, 9);
  });

  it('with predict, a delayed state is extrapolated by its age', () => {
    const { host, ids } = convoyHost({ delay: 0.2, predict: true });
    const history: AgentState[][] = [];
    for (let t = 0; t < 40; t++) {
      const now = ids.map((id) => host.state(id)!);
      history.push(now);
      host.step();
      if (t < 10) continue;
      const old = history[t - 10];
      const i = 2;
      const positions = ids.map((_, j) => (j === i ? now[j].position : (old[j].position.map((x, d) => x + old[j].velocity[d] * 0.2) as Vec3)));
      const velocities = ids.map((_, j) => (j === i ? now[j] : old[j]).velocity);
      const zeta = ids.map((_, r) => ids.map((_, c) => (r === i && c !== i ? 1 : 0)));
      const ref = convoyRhs({ positions, velocities, beta: 1, sigma: 250, zeta })[i];
      const a = host.convoyCommand(ids[i])!;
      expect(Math.hypot(a[0] - ref[0], a[1] - ref[1], a[2] - ref[2])).toBeLessThanOrEqual(1e-9 * Math.max(Math.hypot(...ref), 1e-3));
    }
  });

  it('the same seed gives the same flight; another comms seed another', () => {
    const comms: ConvoyComms = { delay: 0.1, jitter: 0.2, loss: { kind: 'gilbert-elliott', p: 0.1, r: 0.4 }, noise: { position: 1, velocity: 0.2 }, seed: 5 };
    const fly = (c: ConvoyComms) => {
      const { host } = convoyHost(c);
      for (let t = 0; t < 300; t++) host.step();
      return { states: host.states(), stats: host.linkStats('c')! };
    };
    const a = fly(comms);
    expect(fly(comms)).toEqual(a);
    expect(fly({ ...comms, seed: 6 }).states).not.toEqual(a.states);
    const loss = 1 - a.stats.delivered / a.stats.sent;
    expect(loss).toBeGreaterThan(0.1);
    expect(loss).toBeLessThan(0.3);
    expect(a.stats.meanAge).toBeGreaterThan(0.1);
  });

  it('a zero model simulates nothing and changes nothing', () => {
    const fly = (c: ConvoyComms | undefined) => {
      const { host } = convoyHost(c);
      for (let t = 0; t < 200; t++) host.step();
      return host;
    };
    const plain = fly(undefined).states();
    for (const zero of [{}, { delay: 0, jitter: 0, loss: { kind: 'independent' as const, p: 0 }, seed: 9 }, { byType: { quadrotor: {} } }]) {
      const host = fly(zero);
      expect(host.states()).toEqual(plain);
      expect(host.linkStats('c')).toBeUndefined();
    }
  });

  it('rejects a bad model naming the field', () => {
    const { host, ids } = convoyHost(undefined);
    const route: Vec3[] = [[0, 0, 150], [1e5, 0, 150]];
    const plan = { id: 'c', leaderId: ids[0], members: ids, nominalRoute: route, route, revision: 1, params: { ...DEFAULT_CONVOY_PARAMS }, speed: 40, status: 'enroute' as const };
    expect(() => host.setConvoy({ ...plan, comms: { delay: -1 } })).toThrow(/comms.delay/);
    expect(() => host.setConvoy({ ...plan, comms: { loss: { kind: 'gilbert-elliott', p: 0.1, r: 0 } } })).toThrow(/comms.loss.r/);
    expect(() => host.setConvoy({ ...plan, comms: { dealy: 1 } as unknown as ConvoyComms })).toThrow(/dealy/);
  });
});
