import { mkdtemp, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { until } from '@cam/testing';
import { startHub, type RunningHub } from '../../src/server';
import { ScenarioRuns } from '../../src/scenarios/runs';
import { SECRET, sign } from '../auth/helpers';

// The list of scenario runs stays bounded: real `cam run --hub` children against a real hub, each a
// one-agent scenario of a fraction of a second; past `keepEnded` ended runs the oldest are forgotten.

let hub: RunningHub;
let dir: string;

const tiny = JSON.stringify({ name: 'Blink', seed: 1, dt: 0.02, duration: 0.2, world: { origin: { lat: 37.7786, lon: -122.3893, alt: 0 } }, agents: [{ id: 'b1', type: 'quadrotor', position: [0, 0, 30] }] });

beforeAll(async () => {
  dir = await mkdtemp(join(tmpdir(), 'cam-runs-test-'));
  await writeFile(join(dir, 'blink.json'), tiny);
  hub = await startHub({ port: 0, host: '127.0.0.1', webRoot: '/nonexistent', auth: { secret: SECRET, anonymousRoles: ['pilot'] } });
});

afterAll(async () => {
  await hub?.close();
  await rm(dir, { recursive: true, force: true });
});

describe('scenario runs', () => {
  it('keep at most keepEnded ended runs, the newest, and every running one', async () => {
    const token = (sub: string) => sign({ sub, claims: { roles: ['service'] } });
    const runs = new ScenarioRuns({ dir, externalServices: true, hubUrl: () => `http://127.0.0.1:${hub.port}`, token, keepEnded: 2 });
    const ids: string[] = [];
    for (let i = 0; i < 3; i++) {
      const run = await runs.start({ file: 'blink.json' });
      ids.push(run.id);
      await until(() => runs.list().find((r) => r.id === run.id)?.status !== 'running', 60_000, `run ${run.id} to end`);
      expect(runs.list().find((r) => r.id === run.id)?.status).toBe('finished');
    }
    // The first run was forgotten when the third ended.
    expect(runs.list().map((r) => r.id)).toEqual(ids.slice(1));
  }, 120_000);
});
