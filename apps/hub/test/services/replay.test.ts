import { spawn } from 'node:child_process';
import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { AgentAnnouncement, AgentState } from '@cam/protocol';
import { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { recordRun, openRecording, replay, loadScenario } from '@cam/services';
import { CLI_MAIN } from '@cam/services/processes';
import { startCamHub } from '../cam/helpers';

// Replay: a headless recording of the Oracle Park demo (its first 60 s) published into a real hub at high speed;
// a subscriber over a real socket sees, per agent, the recorded sequence of states.

const root = fileURLToPath(new URL('../../../../', import.meta.url));
const bin = CLI_MAIN;
const dir = mkdtempSync(join(tmpdir(), 'cam-replay-'));
const file = join(dir, 'demo-60s.mcap');

let hub: RunningHub;
const recorded = new Map<string, AgentState[]>();

beforeAll(async () => {
  const scenario = await loadScenario(join(root, 'scenarios/oracle-park-sar.json'));
  await recordRun({ ...scenario, duration: 60 }, file);
  const rec = await openRecording(file);
  for await (const m of rec.messages({ topics: ['AgentState'] })) {
    if (m.topic !== 'AgentState') continue;
    if (!recorded.has(m.value.id)) recorded.set(m.value.id, []);
    recorded.get(m.value.id)!.push(m.value);
  }
  await rec.close();
  hub = await startCamHub();
}, 120_000);
afterAll(async () => {
  await hub?.close();
});

/** A subscriber that keeps states and announcements per agent and resolves when every given agent is removed. */
async function watch(name: string, ids: string[]) {
  const states = new Map<string, AgentState[]>();
  const announced = new Map<string, AgentAnnouncement>();
  const client = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: name, ownerKind: 'external' });
  const left = new Set(ids);
  let allRemoved: () => void = () => {};
  const removed = new Promise<void>((resolve) => (allRemoved = resolve));
  client.on('AgentState', (s) => {
    if (!states.has(s.id)) states.set(s.id, []);
    states.get(s.id)!.push(s);
  });
  client.on('AgentAnnouncement', (a) => announced.set(a.id, a));
  client.on('AgentRemoved', (r) => {
    left.delete(r.id);
    if (left.size === 0) allRemoved();
  });
  await client.subscribe({ topics: ['AgentState', 'AgentAnnouncement', 'AgentRemoved'] });
  const within = (ms: number) =>
    Promise.race([removed, new Promise((_, reject) => setTimeout(() => reject(new Error(`not all removed within ${ms} ms; left: ${[...left].join(', ')}`)), ms))]);
  return { client, states, announced, within };
}

const essence = (s: AgentState) => ({ id: s.id, seq: s.seq, t: s.t, position: s.position, velocity: s.velocity, attitude: s.attitude, mode: s.mode });

describe('cam replay', () => {
  it('publishes the recording as a replay owner: a subscriber sees the same sequence of states per agent', async () => {
    const ids = [...recorded.keys()];
    expect(ids.length).toBe(10);
    const w = await watch('replay-watch-1', ids);
    try {
      const stats = await replay({ url: `${hub.url}/hub`, path: file, speed: 30, ownerId: 'replay-1' });
      await w.within(30_000);
      expect(stats.agents).toBe(10);
      expect(stats.refused).toBe(0);
      expect(stats.states).toBe(10 * 10 * 60);
      for (const id of ids) {
        expect(w.announced.get(id)).toMatchObject({ ownerId: 'replay-1', ownerKind: 'replay' });
        expect(w.states.get(id)?.map(essence), id).toEqual(recorded.get(id)!.map(essence));
      }
      // Paced by log time: 60 s at 30x takes about 2 s, not none.
      expect(stats.wallSeconds).toBeGreaterThan(1.5);
    } finally {
      await w.client.close();
    }
  }, 90_000);

  it('as a command, --from starts with the world as it was then; bad flags are refused by name', async () => {
    const ids = [...recorded.keys()];
    const w = await watch('replay-watch-2', ids);
    try {
      const child = spawn(process.execPath, [bin, 'replay', file, '--hub', hub.url, '--speed', '40', '--from', '30', '--id', 'replay-2', '--quiet'], { cwd: root, stdio: ['ignore', 'pipe', 'pipe'] });
      let err = '';
      child.stderr.on('data', (d: Buffer) => (err += d.toString()));
      const code = await new Promise<number | null>((resolve) => child.once('exit', resolve));
      expect(code, err).toBe(0);
      await w.within(30_000);
      for (const id of ids) {
        const got = w.states.get(id)!;
        const want = recorded.get(id)!.filter((s) => s.t >= 30 - 1e-9);
        // The announcement carries the last state before 30 s; the states from 30 s on follow, all of them.
        expect(w.announced.get(id)!.state.t).toBeLessThan(30);
        expect(w.announced.get(id)!.state.t).toBeGreaterThan(29.8);
        expect(got.map(essence).slice(-want.length)).toEqual(want.map(essence));
      }
    } finally {
      await w.client.close();
    }
    const bad = spawn(process.execPath, [bin, 'replay', file, '--hub', hub.url, '--speed', '0'], { cwd: root, stdio: ['ignore', 'ignore', 'pipe'] });
    let err = '';
    bad.stderr.on('data', (d: Buffer) => (err += d.toString()));
    expect(await new Promise((resolve) => bad.once('exit', resolve))).toBe(1);
    expect(err).toContain('--speed: 0 is out of range [0.01, 10000]');
  }, 90_000);
});
