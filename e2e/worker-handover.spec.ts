import { expect, test } from '@playwright/test';
import { agents, distance, hubUrl, openTab, POLL, waitForAgents } from './helpers';

// The headless worker keeps a closed tab's agents in the world: tab A spawns agents and sends one on a
// route, then closes; tab B sees them owned by the worker within a second, still flying the route and
// obeying B's commands. A comes back (same browser context, so the same identity) and takes them home.

test('a closed tab\'s agents are adopted by the worker, fly on, obey others, and go home when the tab returns', async ({ browser }) => {
  const a = await openTab(browser);
  const b = await openTab(browser);
  const ids = await a.page.evaluate(async () => [
    await window.__cam.spawn({ type: 'vtol', position: [-300, 0, 90] }),
    await window.__cam.spawn({ type: 'quadrotor', position: [-300, 60, 50] }),
    await window.__cam.spawn({ type: 'quadrotor', position: [-300, -60, 50] }),
  ]);
  const [routed, commanded] = ids;
  await a.page.evaluate((id) => window.__cam.command(id, { kind: 'waypoints', waypoints: [[900, 0, 90]], speed: 15 }), routed);
  await waitForAgents(b.page, ids, 5_000);
  // B sees the routed one under way before A leaves.
  await b.page.waitForFunction((id) => (window.__cam.agents().find((x) => x.id === id)?.position[0] ?? -1e9) > -290, routed, { ...POLL, timeout: 10_000 });

  const t0 = Date.now();
  await a.page.close();
  const closed = Date.now();
  await b.page.waitForFunction(
    (want) => {
      const seen = new Map(window.__cam.agents().map((x) => [x.id, x]));
      return want.every((id) => seen.get(id)?.ownerKind === 'worker' && seen.get(id)?.owned === false);
    },
    ids,
    { ...POLL, timeout: 5_000 },
  );
  // Timed from the moment the tab is gone (page.close() itself can take a while on a loaded machine).
  const seenAfter = Date.now() - closed;
  test.info().annotations.push({ type: 'hand-over', description: `page.close() took ${closed - t0} ms; B saw the worker own the agents ${seenAfter} ms after` });
  expect(seenAfter, 'B sees the worker own them within a second').toBeLessThan(1_000);
  const owners = new Set((await agents(b.page)).filter((x) => ids.includes(x.id)).map((x) => x.ownerId));
  expect(owners.size).toBe(1);
  expect([...owners][0]).not.toBe(a.ownerId);

  // Still flying the route: further east, no step back, still in waypoint mode.
  const before = (await agents(b.page)).find((x) => x.id === routed)!;
  await b.page.waitForFunction(
    ([id, x0]) => {
      const x = window.__cam.agents().find((y) => y.id === id);
      return !!x && x.position[0] > (x0 as number) + 10 && x.mode === 'waypoint';
    },
    [routed, before.position[0]] as const,
    { ...POLL, timeout: 10_000 },
  );
  const moved = (await agents(b.page)).find((x) => x.id === routed)!;
  expect(Math.abs(moved.position[1])).toBeLessThan(20);

  // A new command from B reaches the worker, which flies it.
  const start = (await agents(b.page)).find((x) => x.id === commanded)!.position;
  await b.page.evaluate((id) => window.__cam.command(id, { kind: 'waypoints', waypoints: [[-300, 260, 50]], speed: 10 }), commanded);
  await b.page.waitForFunction(
    ([id, y0]) => (window.__cam.agents().find((x) => x.id === id)?.position[1] ?? -1e9) > (y0 as number) + 15,
    [commanded, start[1]] as const,
    { ...POLL, timeout: 10_000 },
  );

  // A comes back in the same browser context: same identity, and its agents come home.
  const page = await a.context.newPage();
  page.on('pageerror', (err) => console.error(`[page error] ${err.message}`));
  await page.goto(`${hubUrl()}/?maxFps=10`);
  await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
  expect(await page.evaluate(() => window.__cam.ownerId())).toBe(a.ownerId);
  await page.waitForFunction((want) => want.every((id) => window.__cam.agents().find((x) => x.id === id)?.owned === true), ids, { ...POLL, timeout: 10_000 });
  await b.page.waitForFunction(
    ([want, owner]) => (want as string[]).every((id) => window.__cam.agents().find((x) => x.id === id)?.ownerId === owner),
    [ids, a.ownerId] as const,
    { ...POLL, timeout: 10_000 },
  );
  // At home it goes on flying the route from where the worker had it (no jump back to where A left it):
  // the returned tab and B place it in the same spot.
  const [home, seenByB] = await Promise.all([
    agents(page).then((list) => list.find((x) => x.id === routed)!),
    agents(b.page).then((list) => list.find((x) => x.id === routed)!),
  ]);
  expect(home.position[0]).toBeGreaterThan(moved.position[0] - 5);
  expect(distance(home.position, seenByB.position)).toBeLessThan(30);
  await page.waitForFunction(
    ([id, x0]) => (window.__cam.agents().find((y) => y.id === id)?.position[0] ?? -1e9) > (x0 as number) + 5,
    [routed, home.position[0]] as const,
    { ...POLL, timeout: 10_000 },
  );
  // Clean up: the returned tab removes them on purpose, and B sees them leave.
  for (const id of ids) await page.evaluate((x) => window.__cam.remove(x), id);
  await b.page.waitForFunction((want) => want.every((id) => !window.__cam.agents().some((x) => x.id === id)), ids, { ...POLL, timeout: 5_000 });
  await a.context.close();
  await b.context.close();
});
