import { expect, test } from '@playwright/test';
import { hubUrl, openTab, POLL } from './helpers';

// A tab opened after others have spawned sees the whole world at once, from the hub's snapshot,
// not piecemeal as states trickle in.

test('a tab opened late sees every existing agent at once', async ({ browser }) => {
  const a = await openTab(browser);
  const b = await openTab(browser);
  const fromA = await a.page.evaluate(async () => [await window.__cam.spawn({ type: 'vtol' }), await window.__cam.spawn({ type: 'quadrotor' }), await window.__cam.spawn({ type: 'quadrotor' })]);
  const fromB = await b.page.evaluate(async () => [await window.__cam.spawn({ type: 'vtol' }), await window.__cam.spawn({ type: 'quadrotor' })]);
  const expected = [...fromA, ...fromB];

  const context = await browser.newContext();
  const page = await context.newPage();
  await page.goto(`${hubUrl()}/?maxFps=10`);
  // The first moment the late tab reports itself connected, the snapshot is already applied.
  const firstView = await page.evaluate(
    () =>
      new Promise<{ id: string; type: string; ownerId: string }[]>((resolve) => {
        const check = () => {
          if (window.__cam?.connected()) resolve(window.__cam.agents().map(({ id, type, ownerId }) => ({ id, type, ownerId })));
          else setTimeout(check, 5);
        };
        check();
      }),
  );
  const ids = new Set(firstView.map((x) => x.id));
  for (const id of expected) expect(ids.has(id), `late tab misses ${id}`).toBe(true);
  for (const id of fromA) expect(firstView.find((x) => x.id === id)?.ownerId).toBe(a.ownerId);
  for (const id of fromB) expect(firstView.find((x) => x.id === id)?.ownerId).toBe(b.ownerId);
  expect(firstView.find((x) => x.id === fromA[0])?.type).toBe('vtol');
  expect(firstView.find((x) => x.id === fromA[1])?.type).toBe('quadrotor');

  // It keeps receiving live updates afterwards: a new agent shows up too.
  const later = await a.page.evaluate(() => window.__cam.spawn({ type: 'vtol' }));
  await page.waitForFunction((id) => window.__cam.agents().some((x) => x.id === id), later, { ...POLL, timeout: 2_000 });

  await Promise.all([a.context.close(), b.context.close(), context.close()]);
});
