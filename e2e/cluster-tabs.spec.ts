import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { expect, test } from '@playwright/test';
import { distance, POLL, waitForAgents } from './helpers';
import { startProcess, stopProcess, waitForLine, type Proc } from './own-hub';

// Two tabs on two hub processes share one airspace: `cam cluster --hubs 2` (Redis, two hubs, the
// HAProxy front) as a user runs it; both tabs open the front's address, which balances them over the
// two hubs (each hub's /metrics counts one tab). What one tab spawns the other sees, and the other way
// round; the agents move in both, from states that cross processes through Redis.

async function tabsOn(port: number): Promise<number> {
  const text = await (await fetch(`http://127.0.0.1:${port}/metrics`)).text();
  const line = text.split('\n').find((l) => l.startsWith('cam_connections{owner_kind="tab"}'));
  return line ? Number(line.split(' ').pop()) : 0;
}

test('two tabs on two hub processes through the front share the airspace', async ({ browser }) => {
  test.setTimeout(150_000);
  const state = mkdtempSync(path.join(tmpdir(), 'cam-e2e-cluster-'));
  let cluster: Proc | undefined;
  const contexts: Awaited<ReturnType<typeof browser.newContext>>[] = [];
  try {
    cluster = startProcess('cluster', ['packages/services/bin/cam.mjs', 'cluster', '--hubs', '2', '--port', '0', '--state', state, '--quiet'], { CAM_WORKERS: '0', CAM_SERVICES: '0' });
    await waitForLine(cluster, /cam cluster: ready on/, 90_000);
    const m = /cam cluster: ready on (\S+) \(2 hubs on ports (\d+), (\d+);/.exec(cluster.output.join('\n'))!;
    const front = m[1]!;
    const ports = [Number(m[2]), Number(m[3])];

    // One context per user: each keeps its own sticky cookie, so the front balances the two page loads.
    const open = async () => {
      const context = await browser.newContext();
      contexts.push(context);
      const page = await context.newPage();
      page.on('pageerror', (err) => console.error(`[page error] ${err.message}`));
      await page.goto(`${front}/?maxFps=10`);
      await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
      return page;
    };
    const a = await open();
    const b = await open();
    await expect.poll(async () => [await tabsOn(ports[0]!), await tabsOn(ports[1]!)], { timeout: 10_000 }).toEqual([1, 1]);

    const fromA = await a.evaluate(() => window.__cam.spawn({ type: 'vtol', position: [120, 60, 120] }));
    const fromB = await b.evaluate(() => window.__cam.spawn({ type: 'quadrotor', position: [-90, 40, 60] }));
    // Bounded generously: the states cross Redis between two processes on a loaded machine.
    await waitForAgents(b, [fromA, fromB], 10_000);
    await waitForAgents(a, [fromA, fromB], 10_000);
    const seen = (await b.evaluate(() => window.__cam.agents())).find((x) => x.id === fromA)!;
    expect(seen).toMatchObject({ type: 'vtol', owned: false, ownerKind: 'tab' });
    expect(distance(seen.position, [120, 60, 120])).toBeLessThan(5);
    expect((await a.evaluate(() => window.__cam.agents())).find((x) => x.id === fromB)).toMatchObject({ type: 'quadrotor', owned: false });

    // A command from B to A's agent: A flies it, and B sees it move (states from the other process).
    const target: [number, number, number] = [420, 300, 130];
    await b.evaluate(([id, wp]) => window.__cam.command(id, { kind: 'waypoints', waypoints: [wp], speed: 25 }), [fromA, target] as const);
    await b.waitForFunction(
      ([id, wp, d0]) => {
        const it = window.__cam.agents().find((x) => x.id === id);
        return !!it && it.mode === 'waypoint' && Math.hypot(it.position[0] - wp[0], it.position[1] - wp[1], it.position[2] - wp[2]) < d0 - 30;
      },
      [fromA, target, distance([120, 60, 120], target)] as const,
      { ...POLL, timeout: 15_000 },
    );
  } finally {
    for (const c of contexts) await c.close();
    if (cluster && cluster.child.exitCode === null) {
      cluster.child.kill('SIGINT');
      await cluster.exited;
    }
    await stopProcess(cluster);
    rmSync(state, { recursive: true, force: true });
  }
});
