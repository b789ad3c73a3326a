import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { AgentCommand, ConflictAdvisory } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { AgentHost } from '@cam/sim';
import type { RunningHub } from '../../src/server';
import { CLI_MAIN } from '@cam/services/processes';
import { startCamHub } from '../cam/helpers';

// The conflict service as a separate process (`cam conflicts`) against a real hub: a pilot program
// flies two quadrotors head-on, a monitor subscribes to AgentCommand and ConflictAdvisory. The monitor
// sees the service's advisories relayed by the hub, its velocity commands (the resolution) and then its
// waypoint commands (back to the route); the same advisories come out on the service's stdout; the two
// pass apart instead of through each other.

const root = fileURLToPath(new URL('../../../../', import.meta.url));
const bin = CLI_MAIN;

let hub: RunningHub;
beforeAll(async () => {
  hub = await startCamHub();
});
afterAll(async () => {
  await hub?.close();
});

function until<T>(what: string, ms: number, check: () => T | undefined): Promise<T> {
  return new Promise((resolve, reject) => {
    const started = Date.now();
    const poll = setInterval(() => {
      const v = check();
      if (v !== undefined) {
        clearInterval(poll);
        resolve(v);
      } else if (Date.now() - started > ms) {
        clearInterval(poll);
        reject(new Error(`no ${what} within ${ms} ms`));
      }
    }, 50);
  });
}

describe('conflict service live', () => {
  it('advises and resolves a head-on pair through the hub, then sends both back to their routes', async () => {
    const child: ChildProcess = spawn(process.execPath, [bin, 'conflicts', '--hub', hub.url, '--rpz', '30', '--hpz', '10', '--lookahead', '30', '--period', '0.5'], {
      cwd: root,
      stdio: ['ignore', 'pipe', 'pipe'],
    });
    let stdout = '';
    let stderr = '';
    child.stdout!.on('data', (d: Buffer) => (stdout += d.toString()));
    child.stderr!.on('data', (d: Buffer) => (stderr += d.toString()));
    const exited = new Promise<number | null>((resolve) => child.once('exit', (code) => resolve(code)));
    const url = `${hub.url}/hub`;
    let pilot: CamClient | undefined;
    let monitor: CamClient | undefined;
    let timer: NodeJS.Timeout | undefined;
    try {
      await until('ready line', 30_000, () => (/cam conflicts: ready on/.test(stderr) ? true : undefined)).catch((e: Error) => {
        throw new Error(`${e.message}; stderr:\n${stderr}`);
      });
      monitor = await CamClient.connect({ url, ownerId: 'monitor', ownerKind: 'external' });
      const seen: AgentCommand[] = [];
      const relayed: ConflictAdvisory[] = [];
      monitor.on('AgentCommand', (c) => seen.push(c));
      monitor.on('ConflictAdvisory', (a) => relayed.push(a));
      const snapshot = await monitor.subscribe({ topics: ['AgentCommand', 'ConflictAdvisory'] });
      expect(Object.keys(snapshot)).not.toContain('advisories');

      pilot = await CamClient.connect({ url, ownerId: 'pilot', ownerKind: 'external' });
      const host = new AgentHost({ dt: 0.02, publishHz: 10 });
      pilot.on('AgentCommand', (c) => host.command(c.agentId, c.command));
      for (const [id, x] of [['west', 0], ['east', 450]] as const) {
        const state = host.spawn({ id, type: 'quadrotor', position: [x, 0, 80] });
        await pilot.announce({ id, type: 'quadrotor', ownerId: 'pilot', ownerKind: 'external', name: id, state });
      }
      let last = Date.now();
      let closest = Infinity;
      timer = setInterval(() => {
        const now = Date.now();
        host.advance((now - last) / 1000);
        last = now;
        const a = host.state('west')!.position;
        const b = host.state('east')!.position;
        closest = Math.min(closest, Math.hypot(a[0] - b[0], a[1] - b[1]));
        const due = host.takeDue();
        if (due.length > 0) pilot!.publishStates(due);
      }, 50);
      // The routes go through the hub, so the service learns them as anyone would.
      await pilot.sendCommand({ agentId: 'west', command: { kind: 'waypoints', waypoints: [[900, 0, 80]], speed: 15 }, issuedBy: 'pilot' });
      await pilot.sendCommand({ agentId: 'east', command: { kind: 'waypoints', waypoints: [[-450, 0, 80]], speed: 15 }, issuedBy: 'pilot' });

      const byService = (kind: string, id: string) => seen.find((c) => c.issuedBy === 'cam-conflicts' && c.agentId === id && c.command.kind === kind);
      const velocity = await until('resolution command', 20_000, () => byService('velocity', 'west'));
      expect(byService('velocity', 'east')).toBeDefined();
      // each is pushed away from the other: opposite sideways components
      const other = byService('velocity', 'east')!;
      if (velocity.command.kind === 'velocity' && other.command.kind === 'velocity') {
        expect(Math.sign(velocity.command.velocity[1])).toBe(-Math.sign(other.command.velocity[1]));
        expect(velocity.command.velocity[1]).not.toBe(0);
      }
      const advisories = () => stdout.split('\n').filter(Boolean).map((l) => JSON.parse(l) as ConflictAdvisory);
      const first = await until('advisory on stdout', 10_000, () => advisories().find((a) => a.conflicts.length > 0));
      expect(first.conflicts[0]).toMatchObject({ a: 'east', b: 'west', loss: false });
      expect(first.issuedBy).toBe('cam-conflicts');
      expect(first.resolutions.map((r) => r.agentId).sort()).toEqual(['east', 'west']);
      // The hub relayed the same advisory to the subscriber, as published (the first with conflicts).
      const firstRelayed = await until('advisory through the hub', 10_000, () => relayed.find((a) => a.conflicts.length > 0));
      expect(firstRelayed).toEqual(first);
      const pair = firstRelayed.conflicts[0];
      expect(pair.tcpa).toBeGreaterThan(0);
      expect(pair.tin).not.toBeNull();
      expect(pair.tin!).toBeLessThan(pair.tcpa);

      const resumed = await until('resume command', 40_000, () => byService('waypoints', 'west'));
      expect(resumed.command).toMatchObject({ kind: 'waypoints', waypoints: [[900, 0, 80]], speed: 15 });
      await until('resume command for east', 10_000, () => byService('waypoints', 'east'));
      expect(advisories().some((a) => a.resuming.includes('west'))).toBe(true);
      await until('relayed resumption', 10_000, () => (relayed.some((a) => a.resuming.includes('west')) ? true : undefined));
      // Relayed in the order published: hub times never go back.
      for (let i = 1; i < relayed.length; i++) expect(relayed[i].t).toBeGreaterThanOrEqual(relayed[i - 1].t);
      // they passed apart, not through each other (a straight line would give 0)
      expect(closest).toBeGreaterThan(20);
    } finally {
      if (timer) clearInterval(timer);
      await pilot?.close();
      await monitor?.close();
      child.kill('SIGTERM');
    }
    expect(await exited).toBe(0);
  }, 120_000);
});
