import { mkdtemp, rm, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { startHub, type RunningHub } from '../../src/server';
import { sign, SECRET } from '../auth/helpers';

// /api/scenarios over real HTTP: the folder listed with each file checked, roles (starting needs
// operator), and refusals that name the line and field of a bad file. No run is started here (the
// e2e spec scenario-browser.spec.ts starts one against a hub with the embedded services).

let hub: RunningHub;
let dir: string;

const good = JSON.stringify({ name: 'Tiny', seed: 1, dt: 0.02, duration: 10, world: { origin: { lat: 37.7786, lon: -122.3893, alt: 0 } }, agents: [{ id: 'q1', type: 'quadrotor', position: [0, 0, 30] }] }, null, 2);

beforeAll(async () => {
  dir = await mkdtemp(join(tmpdir(), 'cam-scenarios-test-'));
  await writeFile(join(dir, 'tiny.json'), good);
  await writeFile(join(dir, 'broken.yaml'), 'name: Broken\nseed: 1\ndt: 0.02\nduration: -1\nagents: []\n');
  await writeFile(join(dir, 'notes.txt'), 'not a scenario');
  hub = await startHub({ port: 0, host: '127.0.0.1', webRoot: '/nonexistent', auth: { secret: SECRET, anonymousRoles: ['pilot'] }, scenarios: { dir, externalServices: true } });
});

afterAll(async () => {
  await hub?.close();
  await rm(dir, { recursive: true, force: true });
});

const api = (path: string, init: RequestInit = {}) => fetch(`http://127.0.0.1:${hub.port}${path}`, init);
const post = (body: unknown, token?: string) =>
  api('/api/scenarios/runs', { method: 'POST', headers: { 'Content-Type': 'application/json', ...(token ? { Authorization: `Bearer ${token}` } : {}) }, body: JSON.stringify(body) });

describe('/api/scenarios', () => {
  it('lists the scenario files of the folder, checked', async () => {
    const res = await api('/api/scenarios');
    expect(res.status).toBe(200);
    const { scenarios } = (await res.json()) as { scenarios: { file: string; name?: string; agents?: number; issues?: string[] }[] };
    expect(scenarios.map((s) => s.file)).toEqual(['broken.yaml', 'tiny.json']);
    expect(scenarios[1]).toMatchObject({ name: 'Tiny', agents: 1, duration: 10 });
    expect(scenarios[0].issues?.some((i) => /^broken\.yaml:4:\d+: duration: /.test(i)), JSON.stringify(scenarios[0].issues)).toBe(true);
  });

  it('starting needs the operator role', async () => {
    const res = await post({ file: 'tiny.json' });
    expect(res.status).toBe(403);
    expect(((await res.json()) as { error: string }).error).toBe('starting a scenario needs the operator role; this connection has pilot');
  });

  it('refuses a bad upload with its line and field, an unknown file and a path', async () => {
    const operator = await sign({ claims: { roles: ['operator'] } });
    const bad = good.replace('"duration": 10', '"duration": "ten"');
    const res = await post({ name: 'mine.json', text: bad }, operator);
    expect(res.status).toBe(422);
    const body = (await res.json()) as { error: string; issues: string[] };
    expect(body.error).toBe('scenario mine.json is invalid');
    expect(body.issues).toHaveLength(1);
    expect(body.issues[0]).toMatch(/^mine\.json:5:15: duration: /);
    expect((await post({ file: 'missing.json' }, operator)).status).toBe(404);
    const path = await post({ file: '../package.json' }, operator);
    expect(path.status).toBe(400);
    expect(((await path.json()) as { error: string }).error).toMatch(/^file: must be the name of a \.json or \.yaml file/);
    expect((await post({ nothing: true }, operator)).status).toBe(400);
    expect(((await (await api('/api/scenarios/runs')).json()) as { runs: unknown[] }).runs).toEqual([]);
  });
});
