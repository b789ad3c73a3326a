import type { Page } from '@playwright/test';

// Driving the web app's panels and map as a user would (clicks and keys), for the specs that
// must not reach past the UI.

export type V3 = [number, number, number];

/** Clicks (or double-clicks) the map where the ground point [east, north] is drawn. */
export async function clickGround(page: Page, p: readonly number[], double = false): Promise<void> {
  const box = (await page.locator('#view').boundingBox())!;
  const s = await page.evaluate((q) => window.__cam.project([q[0], q[1], 0]), [p[0], p[1]]);
  if (!s) throw new Error(`[${p.join(', ')}] is off screen`);
  if (double) await page.mouse.dblclick(box.x + s[0], box.y + s[1]);
  else await page.mouse.click(box.x + s[0], box.y + s[1]);
}

/** The Spawn panel: `count` vehicles of a type at a point (laid out 25 m apart). */
export async function spawnFromPanel(page: Page, type: 'vtol' | 'quadrotor', count: number, at: V3): Promise<void> {
  await page.locator('select[name=type]').selectOption(type);
  await page.locator('input[name=count]').fill(String(count));
  await page.locator('select[name=where]').selectOption('point');
  await page.locator('input[name=x]').fill(String(at[0]));
  await page.locator('input[name=y]').fill(String(at[1]));
  await page.locator('input[name=z]').fill(String(at[2]));
  await page.getByTestId('spawn').click();
}

/** Selects every row the agent list shows for `filter` (click the first, shift-click the rest); returns their ids. */
export async function selectRows(page: Page, filter: string, expected: number): Promise<string[]> {
  await page.getByTestId('agent-filter').fill(filter);
  const rows = page.locator('table.agents tbody tr[data-id]');
  await rows.nth(expected - 1).waitFor();
  const ids = await rows.evaluateAll((trs) => trs.map((tr) => (tr as HTMLElement).dataset.id!));
  if (ids.length !== expected) throw new Error(`agent list filtered by '${filter}': ${ids.length} rows, expected ${expected}`);
  await rows.nth(0).click();
  for (let i = 1; i < ids.length; i++) await rows.nth(i).click({ modifiers: ['Shift'] });
  await page.getByTestId('agent-filter').fill('');
  return ids;
}
