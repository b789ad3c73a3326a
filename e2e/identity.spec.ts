import { expect, test } from '@playwright/test';
import { hubUrl, openTab, POLL } from './helpers';

// A tab's owner identity survives a reload (localStorage), two tabs of one browser never share
// one (Web Locks), and a hub that cannot be reached is reported clearly instead of hanging.

test('the owner identity survives a reload, with its agents, and is not shared by two tabs of one browser', async ({ browser }) => {
  const tab = await openTab(browser);
  expect(tab.ownerId).toMatch(/^tab-[0-9a-f]{8}$/);
  const id = await tab.page.evaluate(() => window.__cam.spawn({ type: 'vtol', position: [-200, 100, 110] }));
  await tab.page.reload();
  await tab.page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
  expect(await tab.page.evaluate(() => window.__cam.ownerId())).toBe(tab.ownerId);
  // The reloaded tab gets its agent back (a worker held it meanwhile) and flies it again.
  await tab.page.waitForFunction((agentId) => window.__cam.agents().some((a) => a.id === agentId && a.owned), id, { ...POLL, timeout: 15_000 });
  await tab.page.evaluate((agentId) => window.__cam.command(agentId, { kind: 'waypoints', waypoints: [[0, 100, 110]], speed: 20 }), id);
  await tab.page.waitForFunction(
    (agentId) => {
      const a = window.__cam.agents().find((x) => x.id === agentId);
      return !!a && a.owned && a.mode === 'waypoint' && a.position[0] > -180;
    },
    id,
    { ...POLL, timeout: 15_000 },
  );

  // A second tab in the same browser context (same localStorage) takes another identity.
  const second = await tab.context.newPage();
  await second.goto(`${hubUrl()}/?maxFps=10`);
  await second.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
  const secondId = await second.evaluate(() => window.__cam.ownerId());
  expect(secondId).toMatch(/^tab-[0-9a-f]{8}$/);
  expect(secondId).not.toBe(tab.ownerId);
  await tab.context.close();
});

test('an unreachable hub is reported, with the reason, and retried', async ({ browser }) => {
  const context = await browser.newContext();
  const page = await context.newPage();
  // Port 9 (discard) on loopback: nothing listens there.
  await page.goto(`${hubUrl()}/?maxFps=10&hub=${encodeURIComponent('http://127.0.0.1:9/hub')}`);
  await page.waitForFunction(() => window.__cam?.status() === 'unreachable', undefined, { ...POLL, timeout: 30_000 });
  expect(await page.evaluate(() => window.__cam.connected())).toBe(false);
  const banner = page.locator('#banner');
  await expect(banner).toBeVisible();
  await expect(banner).toContainText('Hub unreachable');
  await expect(banner).toContainText('retrying in');
  await expect(page.getByTestId('status')).toHaveText('Hub unreachable');
  const refused = await page.evaluate(() => window.__cam.spawn({ type: 'vtol' }).then(() => 'spawned', (e: Error) => e.message));
  expect(refused).toContain('not connected to the hub');
  await context.close();
});
