import { spawn } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CLI_MAIN } from '@cam/services/processes';
import type { RunningHub } from '../../../src/server';
import { announcement, connect, startHandoverHub, until, within } from './helpers';

// `cam worker` as its own process: it says Hello with its capacity, adopts, and refuses bad arguments by name.

const ROOT = fileURLToPath(new URL('../../../../../', import.meta.url));
const BIN = CLI_MAIN;

function run(args: string[]) {
  const child = spawn(process.execPath, [BIN, 'worker', ...args], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  child.stderr.on('data', (c: Buffer) => (err += c.toString()));
  const exited = new Promise<number | null>((resolve) => child.once('exit', (code) => resolve(code)));
  return { child, exited, stderr: () => err };
}

describe('cam worker', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startHandoverHub({ graceMs: 500 });
  });
  afterAll(async () => {
    await hub?.close();
  });

  it('joins the hub with its capacity and adopts no more than that', async () => {
    const w = run(['--hub', hub.url, '--id', 'worker-cli', '--capacity', '2']);
    try {
      const session = await until(async () => (await hub.cam.store.listSessions()).find((s) => s.ownerId === 'worker-cli'), 20_000, 'the worker session');
      expect(session).toMatchObject({ ownerKind: 'worker', capacity: 2 });
      const tab = await connect(hub, 'tab-cli');
      for (const id of ['cli-1', 'cli-2', 'cli-3']) await tab.announce(announcement(id, 'tab-cli', [0, 0, 40]));
      await tab.close();
      await until(async () => (await hub.cam.store.agentsOfConnection(session.connectionId)).length === 2, 2_000, 'two agents on the worker');
      expect(hub.handover!.heldAgents()).toEqual(['cli-3']);
      // SIGTERM: it closes cleanly, and its agents are held again (no other worker), not lost.
      w.child.kill('SIGTERM');
      expect(await within(w.exited, 10_000, 'the worker to exit')).toBe(0);
      await until(() => hub.handover!.heldAgents().length === 3, 2_000, 'all three held');
    } finally {
      w.child.kill('SIGKILL');
    }
  });

  it('refuses to start without a hub, or with a capacity out of range, naming the option', async () => {
    const none = run([]);
    expect(await within(none.exited, 20_000, 'exit')).toBe(1);
    expect(none.stderr()).toContain('--hub');
    const bad = run(['--hub', hub.url, '--capacity', '0']);
    expect(await within(bad.exited, 20_000, 'exit')).toBe(1);
    expect(bad.stderr()).toContain('--capacity: 0 is out of range [1, 100000]');
  });
});
