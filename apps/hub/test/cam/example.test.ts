import { execFile } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, hubUrl, nextEvent, startCamHub } from './helpers';

// examples/list-agents.ts runs as an external program against a real hub.

const ROOT = fileURLToPath(new URL('../../../../', import.meta.url));

describe('examples/list-agents.ts', () => {
  let hub: RunningHub;
  let owner: CamClient;
  beforeAll(async () => {
    hub = await startCamHub();
    owner = await connect(hub, 'tab-example');
    await owner.announce(announcement('example-1', 'tab-example'));
  });
  afterAll(async () => {
    await owner.close();
    await hub.close();
  });

  it('lists the agents and the owner gets its waypoint command', async () => {
    const command = nextEvent(owner, 'AgentCommand', (c) => c.agentId === 'example-1', 30_000);
    const output = await new Promise<string>((resolve, reject) => {
      execFile(process.execPath, ['--import', 'tsx', 'examples/list-agents.ts', hubUrl(hub)], { cwd: ROOT, timeout: 30_000 }, (error, stdout, stderr) =>
        error ? reject(new Error(`${error.message}\n${stderr}`)) : resolve(stdout),
      );
    });
    expect(output).toContain('1 agent(s)');
    expect(output).toMatch(/example-1\s+quadrotor\s+owner tab-example \(tab, epoch 1\)/);
    expect(output).toContain('sent example-1 a waypoint command');
    const got = await command;
    expect(got.command).toEqual({ kind: 'waypoints', waypoints: [[200, 200, 80], [0, 0, 80]], speed: 12 });
  });
});
