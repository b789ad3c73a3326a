import { expect, test } from '@playwright/test';
import { openTab, POLL, waitForAgents } from './helpers';
import { clickGround, spawnFromPanel, type V3 } from './ui';

// Forming a convoy from the UI alone: spawn four air taxis from the Spawn panel, select them in the
// agent list, pick the leader, draw the route on the map, start. Another tab sees the convoy with
// its route and its members flying it; re-route and disband from the same panel reach it too.

test('a convoy formed in the panel appears in another tab with its route; re-route and disband from the panel', async ({ browser }) => {
  const a = await openTab(browser);
  const b = await openTab(browser);
  const { page } = a;
  await spawnFromPanel(page, 'vtol', 4, [-600, -300, 150]);
  await page.waitForFunction(() => window.__cam.agents().filter((x) => x.owned).length === 4, undefined, { ...POLL, timeout: 15_000 });
  const ids = (await page.evaluate(() => window.__cam.agents().filter((x) => x.owned).map((x) => x.id))).sort();
  await waitForAgents(b.page, ids, 5_000);

  // Select the four in the agent list (click, then shift-click).
  await page.locator(`table.agents tr[data-id="${ids[0]}"]`).click();
  for (const id of ids.slice(1)) await page.locator(`table.agents tr[data-id="${id}"]`).click({ modifiers: ['Shift'] });
  expect((await page.evaluate(() => window.__cam.selected())).sort()).toEqual(ids);
  const panel = page.getByTestId('convoy-panel');
  await expect(panel.getByTestId('convoy-members')).toContainText('4 selected');
  await panel.getByTestId('convoy-leader').selectOption(ids[2]);
  await panel.getByTestId('convoy-altitude').fill('180');

  // The route, on a top-down map (between the metrics panel on the left and the panels on the right): two clicks and a double-click.
  await page.evaluate(() => window.__cam.view([300, -1, 3400], [300, 0, 0]));
  const route: V3[] = [[-200, 0, 180], [300, 200, 180], [800, 200, 180]];
  await panel.getByTestId('convoy-draw').click();
  await clickGround(page, route[0]);
  await clickGround(page, route[1]);
  await clickGround(page, route[2], true);
  await expect(panel.getByTestId('convoy-route-info')).toHaveText('3 waypoints');
  await panel.getByTestId('convoy-speed').fill('25');
  await panel.getByTestId('convoy-start').click();
  await expect(panel.getByTestId('convoy-message')).toContainText('started');

  // The other tab: the plan, its route drawn (the leader's start and the three waypoints), members in convoy mode.
  const convoyId = await page.evaluate(() => window.__cam.convoys()[0]?.id);
  expect(convoyId).toBe('convoy-1');
  await b.page.waitForFunction((id) => window.__cam.drawn().convoys.some((c) => c.id === id && c.routePoints === 4), convoyId, { ...POLL, timeout: 10_000 });
  const plan = await b.page.evaluate((id) => window.__cam.convoys().find((c) => c.id === id)!, convoyId);
  expect(plan).toMatchObject({ leaderId: ids[2], speed: 25, status: 'enroute', revision: 0, params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30, coupling: 'mean' } });
  expect(plan.members.sort()).toEqual(ids);
  plan.route.slice(1).forEach((p, i) => {
    expect(Math.hypot(p[0] - route[i][0], p[1] - route[i][1])).toBeLessThan(15); // a click lands within a pixel or two (about 5 m a pixel here)
    expect(p[2]).toBe(180);
  });
  await b.page.waitForFunction((m) => m.every((id) => window.__cam.agents().find((x) => x.id === id)?.mode === 'convoy'), ids, { ...POLL, timeout: 10_000 });
  // The leader heads along the route: closer to the first waypoint than it started.
  await b.page.waitForFunction(([id, wp, d0]) => {
    const l = window.__cam.agents().find((x) => x.id === id)!;
    return Math.hypot(l.position[0] - wp[0], l.position[1] - wp[1]) < d0 - 60;
  }, [ids[2], plan.route[1], Math.hypot(plan.route[0][0] - plan.route[1][0], plan.route[0][1] - plan.route[1][1])] as const, { ...POLL, timeout: 20_000 });

  // Re-route from the panel: two new waypoints, Enter finishes.
  await page.getByTestId(`convoy-reroute-${convoyId}`).click();
  await clickGround(page, [0, -400, 180]);
  await clickGround(page, [600, -500, 180]);
  await page.keyboard.press('Enter');
  await b.page.waitForFunction((id) => {
    const p = window.__cam.convoys().find((c) => c.id === id);
    return !!p && p.revision === 1 && p.route.length === 3 && window.__cam.drawn().convoys.some((c) => c.id === id && c.routePoints === 3);
  }, convoyId, { ...POLL, timeout: 10_000 });

  // Disband: the plan says so everywhere, the members hold.
  await page.getByTestId(`convoy-disband-${convoyId}`).click();
  await b.page.waitForFunction((id) => window.__cam.convoys().find((c) => c.id === id)?.status === 'disbanded', convoyId, { ...POLL, timeout: 10_000 });
  await b.page.waitForFunction((m) => m.every((id) => window.__cam.agents().find((x) => x.id === id)?.mode === 'hold'), ids, { ...POLL, timeout: 10_000 });

  // A bad form names the field: one member only.
  await page.evaluate((id) => window.__cam.select([id]), ids[0]);
  const err = await page.evaluate(() => window.__cam.formConvoy({ route: [[0, 0, 100]], speed: 20 }).then(() => 'formed', (e: Error) => e.message));
  expect(err).toMatch(/^formConvoy: members: a convoy needs at least 2 members/);
  const err2 = await page.evaluate((m) => window.__cam.formConvoy({ members: m, route: [[0, 0, 100]], speed: 500 }).then(() => 'formed', (e: Error) => e.message), ids);
  expect(err2).toBe('formConvoy: speed: must be m/s from 1 to 150, got 500');
  await a.context.close();
  await b.context.close();
});
