import { expect, test } from '@playwright/test';
import { agent, openTab, POLL } from './helpers';

// What a researcher does with the mouse: spawn from the panel, click a vehicle to select it, send
// it somewhere with "Fly here…" and a click on the ground, hold it, and read the agent list.

test('spawn, select, fly here and hold through the panels and the canvas', async ({ browser }) => {
  const { page, context } = await openTab(browser);

  // Spawn two quadrotors at a point from the Spawn panel.
  await page.locator('select[name=type]').selectOption('quadrotor');
  await page.locator('input[name=count]').fill('2');
  await page.locator('select[name=where]').selectOption('point');
  await page.locator('input[name=x]').fill('-100');
  await page.locator('input[name=y]').fill('-200');
  await page.locator('input[name=z]').fill('90');
  await page.getByTestId('spawn').click();
  await page.waitForFunction(() => window.__cam.agents().filter((a) => a.owned && a.type === 'quadrotor').length === 2, undefined, { ...POLL, timeout: 10_000 });
  const quads = (await page.evaluate(() => window.__cam.agents())).filter((a) => a.owned);
  for (const q of quads) expect(Math.hypot(q.position[0] + 100, q.position[1] + 200)).toBeLessThan(40);
  await expect(page.locator('table.agents tbody tr')).toHaveCount(2);
  await expect(page.locator('table.agents tbody tr').first()).toContainText('this tab');

  // Look at the first one from close by and click it.
  const target = quads[0];
  await page.evaluate(([x, y, z]) => window.__cam.view([x - 60, y - 60, z + 40], [x, y, z]), target.position);
  await page.waitForFunction((id) => window.__cam.screenPosition(id) !== undefined, target.id, { ...POLL, timeout: 10_000 });
  const start = await page.evaluate(() => window.__cam.stats().frames);
  await page.waitForFunction((f) => window.__cam.stats().frames > f + 2, start, { ...POLL, timeout: 20_000 });
  const [sx, sy] = (await page.evaluate((id) => window.__cam.screenPosition(id), target.id))!;
  await page.mouse.click(sx, sy);
  await page.waitForFunction((id) => window.__cam.selected().includes(id), target.id, { ...POLL, timeout: 5_000 });
  await expect(page.locator('table.agents tr.selected')).toHaveCount(1);

  // Fly here…, then a click on the ground below the middle of the view.
  await page.getByTestId('fly').click();
  const box = (await page.locator('#view').boundingBox())!;
  await page.mouse.click(box.x + 200, box.y + box.height - 80);
  await page.waitForFunction((id) => window.__cam.agents().find((a) => a.id === id)?.mode === 'waypoint', target.id, { ...POLL, timeout: 10_000 });
  await expect(page.getByTestId('command-message')).toContainText('Sent to 1 vehicle');

  // Hold stops it.
  await page.getByTestId('hold').click();
  await page.waitForFunction((id) => window.__cam.agents().find((a) => a.id === id)?.mode === 'hold', target.id, { ...POLL, timeout: 10_000 });
  expect((await agent(page, target.id))?.owned).toBe(true);
  await context.close();
});
