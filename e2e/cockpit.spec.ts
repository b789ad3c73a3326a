import { expect, test, type Page } from '@playwright/test';
import { agent, distance, openTab, POLL, waitForAgents } from './helpers';

// The cockpit: the camera follows a selected vehicle (through a hand-over to the worker when its
// tab closes), frames a selection, switches to the top-down map view; the inspector shows the
// agent's state; the help overlay and collapsible panels answer the keyboard.

type V3 = [number, number, number];

async function viewport(page: Page): Promise<{ width: number; height: number }> {
  return page.evaluate(() => ({ width: (document.getElementById('view') as HTMLCanvasElement).clientWidth, height: (document.getElementById('view') as HTMLCanvasElement).clientHeight }));
}

async function settle(page: Page): Promise<void> {
  await page.waitForFunction(() => !window.__cam.cameraMoving(), undefined, { ...POLL, timeout: 15_000 });
}

test('follow keeps the selected vehicle near the screen centre while it flies 500 m, through a hand-over', async ({ browser }) => {
  const owner = await openTab(browser);
  const viewer = await openTab(browser);
  const start: V3 = [-300, -200, 120];
  const id = await owner.page.evaluate((p) => window.__cam.spawn({ type: 'vtol', position: p }), start);
  await waitForAgents(viewer.page, [id], 5_000);

  // The viewer selects it by clicking its row, then presses L (follow).
  await viewer.page.locator(`table.agents tr[data-id="${id}"]`).click();
  await viewer.page.keyboard.press('l');
  expect(await viewer.page.evaluate(() => window.__cam.following())).toBe(id);
  const { width, height } = await viewport(viewer.page);
  const centreOff = async () => {
    const s = await viewer.page.evaluate((a) => window.__cam.screenPosition(a), id);
    return s ? Math.hypot(s[0] - width / 2, s[1] - height / 2) : Infinity;
  };
  // The glide brings it to the centre (from the opening view, hundreds of metres away).
  await viewer.page.waitForFunction(([a, w, h]) => {
    const s = window.__cam.screenPosition(a);
    return !!s && Math.hypot(s[0] - w / 2, s[1] - h / 2) < 20;
  }, [id, width, height] as const, { ...POLL, timeout: 15_000 });

  // 800 m east at 30 m/s; halfway the owner's tab closes and the worker takes the agent over.
  const target: V3 = [start[0] + 800, start[1], start[2]];
  await owner.page.evaluate(([a, wp]) => window.__cam.command(a, { kind: 'waypoints', waypoints: [wp], speed: 30 }), [id, target] as const);
  let worst = 0;
  let samples = 0;
  let closed = false;
  let flown = 0;
  const deadline = Date.now() + 60_000;
  while (flown < 500 && Date.now() < deadline) {
    const seen = await agent(viewer.page, id);
    if (seen) flown = distance(seen.position, start);
    if (!closed && flown > 200) {
      await owner.page.close(); // abrupt tab loss: the hub hands the agent to the worker
      closed = true;
    }
    worst = Math.max(worst, await centreOff());
    samples++;
    await viewer.page.waitForTimeout(0); // yield between samples; each evaluate is itself a round trip
  }
  expect(flown, 'the agent flew 500 m').toBeGreaterThanOrEqual(500);
  expect(samples).toBeGreaterThan(10);
  // Near the centre all the way: within 12 % of the smaller side of the view.
  expect(worst, `farthest from the centre, px (${samples} samples)`).toBeLessThan(0.12 * Math.min(width, height));
  const after = await agent(viewer.page, id);
  expect(after?.ownerKind, 'the worker owns it now').toBe('worker');
  expect(await viewer.page.evaluate(() => window.__cam.following())).toBe(id);
  await owner.context.close();
  await viewer.context.close();
});

test('frame, top view, reset; the inspector shows the agent state; help and panels from the keyboard', async ({ browser }) => {
  const tab = await openTab(browser);
  const { page } = tab;
  const spots: V3[] = [[600, 400, 80], [900, 650, 140], [750, 300, 60]];
  const ids: string[] = [];
  for (const p of spots) ids.push(await page.evaluate((q) => window.__cam.spawn({ type: 'quadrotor', position: q }), p));
  const { width, height } = await viewport(page);

  // Frame (F): every selected vehicle on screen, their centre near the screen's.
  await page.waitForFunction((n) => window.__cam.stats().agentsDrawn >= n, ids.length, { ...POLL, timeout: 10_000 });
  await page.evaluate((s) => window.__cam.select(s), ids);
  await page.keyboard.press('f');
  expect(await page.evaluate(() => window.__cam.cameraMoving()), 'F started a glide').toBe(true);
  await settle(page);
  const shown = await page.evaluate((s) => s.map((a) => window.__cam.screenPosition(a)), ids);
  for (const s of shown) {
    expect(s, 'every framed vehicle is on screen').toBeTruthy();
    expect(s![0]).toBeGreaterThan(0);
    expect(s![0]).toBeLessThan(width);
  }
  const mid = spots.reduce((m, p) => [m[0] + p[0] / 3, m[1] + p[1] / 3, m[2] + p[2] / 3], [0, 0, 0] as number[]) as V3;
  const midScreen = await page.evaluate((p) => window.__cam.project(p), mid);
  expect(Math.hypot(midScreen![0] - width / 2, midScreen![1] - height / 2)).toBeLessThan(0.2 * Math.min(width, height));

  // Top view (T): north is up the screen, east to the right, a metre east and north the same length.
  await page.keyboard.press('t');
  await settle(page);
  expect(await page.evaluate(() => window.__cam.topView())).toBe(true);
  const [c, n, e] = await page.evaluate((p) => [p, [p[0], p[1] + 100, p[2]], [p[0] + 100, p[1], p[2]]].map((q) => window.__cam.project(q as [number, number, number])), mid);
  expect(Math.abs(n![0] - c![0])).toBeLessThan(3);
  expect(n![1]).toBeLessThan(c![1] - 10);
  expect(Math.abs(e![1] - c![1])).toBeLessThan(3);
  expect(e![0]).toBeGreaterThan(c![0] + 10);
  expect(Math.abs(Math.abs(n![1] - c![1]) - Math.abs(e![0] - c![0]))).toBeLessThan(3);
  await page.getByTestId('view-top').click();
  await settle(page);
  expect(await page.evaluate(() => window.__cam.topView())).toBe(false);

  // Reset (R): the opening view, not following anything.
  await page.keyboard.press('r');
  await settle(page);
  const home = await page.evaluate(() => window.__cam.project([0, 0, 40]));
  expect(Math.hypot(home![0] - width / 2, home![1] - height / 2)).toBeLessThan(3);

  // Inspector: one vehicle flying a two-leg route; the panel and inspect() agree with its state.
  const id = ids[0];
  const route: V3[] = [[700, 500, 120], [800, 500, 120]];
  await page.evaluate(([a, wps]) => window.__cam.command(a, { kind: 'waypoints', waypoints: wps, speed: 10 }), [id, route] as const);
  await page.evaluate((a) => window.__cam.select([a]), id);
  await page.waitForFunction((a) => {
    const i = window.__cam.inspect(a);
    return !!i && i.mode === 'waypoint' && i.speed > 3 && i.ageS !== undefined;
  }, id, { ...POLL, timeout: 15_000 });
  const [i, me] = await page.evaluate((a) => [window.__cam.inspect(a)!, window.__cam.agents().find((x) => x.id === a)!], id);
  expect(i).toMatchObject({ id, ownerId: tab.ownerId, ownerKind: 'tab', owned: true, mode: 'waypoint', type: 'quadrotor' });
  expect(i.command?.kind).toBe('waypoints');
  expect(i.command?.waypoints).toEqual(route);
  expect(distance(i.position, me.position)).toBeLessThan(Math.max(3, 0.5 * i.speed));
  const back = await page.evaluate((p) => window.__cam.toEnu({ lat: p.lat, lon: p.lon, alt: p.alt }), i.geodetic);
  expect(distance(back, i.position)).toBeLessThan(0.05);
  expect(i.speed).toBeCloseTo(Math.hypot(...i.velocity), 6);
  expect(i.climbRate).toBeCloseTo(i.velocity[2], 6);
  const heading = ((Math.atan2(i.velocity[0], i.velocity[1]) * 180) / Math.PI + 360) % 360;
  expect(i.heading).toBeCloseTo(heading, 3);
  expect(i.ageS!).toBeLessThan(2);
  expect(i.epoch).toBeGreaterThanOrEqual(1);
  const panel = page.getByTestId('inspector');
  await expect(panel.locator('[data-field=owner]')).toContainText(tab.ownerId);
  await expect(panel.locator('[data-field=ownerKind]')).toHaveText('browser tab');
  await expect(panel.locator('[data-field=command]')).toContainText('waypoints: 2');
  await expect(panel.locator('[data-field=mode]')).toHaveText('waypoint');
  await expect(panel.locator('[data-field=epoch]')).toHaveText(String(i.epoch));
  await expect(panel.locator('[data-field=geodetic]')).toContainText('37.7');
  // The command is drawn, with a marker per waypoint.
  expect(await page.evaluate(() => window.__cam.drawnCommand())).toBe(2);

  // Cursor readout and distance tool.
  await page.mouse.move(width / 2, height / 2);
  await page.waitForFunction(() => window.__cam.cursor() !== undefined, undefined, { ...POLL, timeout: 5_000 });
  await expect(page.getByTestId('cursor')).toContainText('°');
  expect(await page.evaluate(() => window.__cam.measure([0, 0], [300, 400]))).toBeCloseTo(500, 6);
  await expect(page.getByTestId('distance')).toHaveText('distance 500.0 m');
  await expect(page.getByTestId('hub-time')).toContainText('UTC');

  // Help (?) opens and Esc closes it; a panel heading collapses with Enter.
  await page.locator('body').press('?');
  await expect(page.getByTestId('help')).toBeVisible();
  await expect(page.getByTestId('help')).toContainText('frame the selection');
  await page.keyboard.press('Escape');
  await expect(page.getByTestId('help')).toBeHidden();
  const heading2 = page.getByTestId('inspector').locator('h2');
  await heading2.focus();
  await page.keyboard.press('Enter');
  await expect(heading2).toHaveAttribute('aria-expanded', 'false');
  await expect(page.getByTestId('inspector-body')).toBeHidden();
  await page.keyboard.press('Enter');
  await expect(page.getByTestId('inspector-body')).toBeVisible();

  // The agent list filters and sorts; owner names are shown whole.
  await page.getByTestId('agent-filter').fill(ids[1]);
  await expect(page.locator('table.agents tbody tr')).toHaveCount(1);
  await expect(page.locator('table.agents tbody tr td.owner')).toHaveText(`this tab`);
  await page.getByTestId('agent-filter').fill('');
  await expect(page.locator('table.agents tbody tr')).toHaveCount(3);
  await tab.context.close();
});
