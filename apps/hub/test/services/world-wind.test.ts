import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { hostWind, type CamClient } from '@cam/client';
import { DEFAULT_WORLD, type AgentState, type WindSpec } from '@cam/protocol';
import { LiveHost } from '@cam/services';
import { AgentHost } from '@cam/sim';
import type { RunningHub } from '../../src/server';
import { startCamHub } from '../cam/helpers';
import { windFromEnv } from '../../src/wind-env';
import { announcement, connect, nextEvent, startWorker, state, type WorkerProcess } from './worker/helpers';

// The world's wind reaches every owner: the hub sends it in the world (Welcome, snapshots), and the
// headless worker (its own process) and the live host build their AgentHost from it. The wind is
// stronger than a quadrotor's top speed (16 m/s), so a held quadrotor drifts downwind: in still air it
// would not move at all.

const WIND: WindSpec = { steady: [25, 0, 0], gusts: { amplitude: 1, seed: 11 }, epoch: Date.now() - 20_000 };

describe('the world\'s wind for every owner', () => {
  let hub: RunningHub;
  let worker: WorkerProcess;
  let watcher: CamClient;

  beforeAll(async () => {
    hub = await startCamHub({ cam: { world: { ...DEFAULT_WORLD, wind: WIND } }, handover: { graceMs: 1_000 } });
    worker = await startWorker(hub, 'wind-worker', 10);
    watcher = await connect(hub, 'wind-watcher', 'external');
    await watcher.subscribe({ topics: ['AgentState', 'OwnershipChanged'] });
  });

  afterAll(async () => {
    await watcher?.close();
    await worker?.stop();
    await hub?.close();
  });

  it('is in the world every client is told about', async () => {
    expect(watcher.world.wind).toEqual(WIND);
    expect((await watcher.getSnapshot()).world.wind).toEqual(WIND);
  });

  it('a worker that adopts a held quadrotor flies it in the wind: it drifts downwind', async () => {
    const tab = await connect(hub, 'wind-tab');
    const { epoch } = await tab.announce(announcement('held-1', 'wind-tab', [0, 0, 80]));
    tab.publishStates([{ ...state('held-1', 1, [0, 0, 80]), epoch }]);
    const adopted = nextEvent(watcher, 'OwnershipChanged', (o) => o.id === 'held-1' && o.ownerId === 'wind-worker', 10_000);
    await tab.close();
    await adopted;
    const drifted = await nextEvent(watcher, 'AgentState', (s) => s.id === 'held-1' && s.position[0] > 10, 10_000);
    expect(drifted.mode).toBe('hold');
    expect(drifted.velocity[0]).toBeGreaterThan(5); // 25 m/s of wind against at most 16 of its own
    expect(Math.abs(drifted.position[1])).toBeLessThan(drifted.position[0]);
  });

  it('the live host flies its own agents in it, on the gusts\' clock (hub time - epoch)', async () => {
    const client = await connect(hub, 'wind-runner', 'service');
    const before = client.hubNow();
    const live = await LiveHost.start({ client, ownerId: 'wind-runner', warn: () => {} });
    try {
      const expectedTick = ((before - WIND.epoch!) / 1000) / live.host.dt;
      // Its clock starts at the wind's time now (to within the start-up time and load).
      expect(live.host.tick).toBeGreaterThanOrEqual(Math.floor(expectedTick) - 1);
      expect(live.host.tick).toBeLessThan(expectedTick + 5 / live.host.dt);
      await live.spawn({ id: 'held-2', type: 'quadrotor', position: [0, 100, 80], mode: 'hold' }, 'held-2');
      const drifted = await nextEvent(watcher, 'AgentState', (s) => s.id === 'held-2' && s.position[0] > 10, 10_000);
      expect(drifted.position[1]).toBeCloseTo(100, -1);
    } finally {
      await live.stop(true);
      await client.close();
    }
  });
});

describe('hostWind', () => {
  const world = { ...DEFAULT_WORLD, wind: { ...WIND, epoch: 1_000_000 } };

  it('is still air without a wind, and no clock change', () => {
    expect(hostWind(DEFAULT_WORLD, 5_000_000, 0.02)).toEqual({});
    const { epoch: _epoch, ...noEpoch } = WIND;
    expect(hostWind({ ...DEFAULT_WORLD, wind: noEpoch }, 5_000_000, 0.02)).toEqual({ wind: noEpoch });
  });

  it('starts two owners that join at different moments on one gust clock: they fly the same from then on', () => {
    // Owner A joins at hub time 1,010,000 ms, owner B 4 s later; A has flown 200 ticks by then.
    const a = new AgentHost({ dt: 0.02, ...hostWind(world, 1_010_000, 0.02) });
    const b = new AgentHost({ dt: 0.02, ...hostWind(world, 1_014_000, 0.02) });
    expect(a.tick).toBe(500);
    expect(b.tick).toBe(700);
    for (let i = 0; i < 200; i++) a.step();
    const spec = { id: 'q', type: 'quadrotor' as const, position: [0, 0, 80] as [number, number, number], mode: 'hold' as const };
    a.spawn(spec);
    b.spawn(spec);
    const track = (h: AgentHost): AgentState['position'][] => {
      const out: AgentState['position'][] = [];
      for (let i = 0; i < 300; i++) {
        h.step();
        out.push(h.state('q')!.position);
      }
      return out;
    };
    const ta = track(a);
    expect(track(b)).toEqual(ta);
    // and the gusts matter: a host on another clock flies differently
    const c = new AgentHost({ dt: 0.02, ...hostWind(world, 1_012_000, 0.02) });
    c.spawn(spec);
    expect(track(c)).not.toEqual(ta);
  });
});

describe('CAM_WIND', () => {
  it('is the default world with the wind, its epoch the hub\'s start unless given', () => {
    expect(windFromEnv(undefined, 5)).toBeUndefined();
    expect(windFromEnv('  ', 5)).toBeUndefined();
    expect(windFromEnv('{"steady":[5,0,0]}', 1234)).toEqual({ ...DEFAULT_WORLD, wind: { steady: [5, 0, 0], epoch: 1234 } });
    expect(windFromEnv('{"steady":[5,0,0],"epoch":7}', 1234)?.wind?.epoch).toBe(7);
  });

  it('refuses bad input naming the field', () => {
    expect(() => windFromEnv('{steady', 0)).toThrow(/^CAM_WIND must be a JSON wind spec/);
    expect(() => windFromEnv('{"steady":[5,0]}', 0)).toThrow(/^CAM_WIND: steady/);
    expect(() => windFromEnv('{"steady":[5,0,0],"shear":2}', 0)).toThrow(/^CAM_WIND: shear: /);
    expect(() => windFromEnv('{"steady":[5,0,0],"gusts":{"amplitude":1}}', 0)).toThrow(/^CAM_WIND: gusts\.seed: /);
    expect(() => windFromEnv('{"steady":[5,0,0],"speed":3}', 0)).toThrow(/^CAM_WIND: .*speed/);
  });
});
