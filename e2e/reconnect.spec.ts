import { expect, test, type WebSocketRoute } from '@playwright/test';
import { agent, hubUrl, openTab, POLL, waitForAgents } from './helpers';

// A socket cut without closing the tab (page.routeWebSocket; setOffline would not cut an open
// WebSocket): the tab says it is reconnecting, comes back by itself, keeps its agents, and the
// others go on seeing and commanding them.

test('a tab whose socket is cut reconnects and keeps its agents', async ({ browser }) => {
  const context = await browser.newContext();
  const page = await context.newPage();
  const routes: { page: WebSocketRoute; server: WebSocketRoute }[] = [];
  await page.routeWebSocket(/\/hub/, (ws) => {
    const server = ws.connectToServer();
    routes.push({ page: ws, server });
  });
  await page.goto(`${hubUrl()}/?maxFps=10`);
  await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
  const ownerId = await page.evaluate(() => window.__cam.ownerId());
  const id = await page.evaluate(() => window.__cam.spawn({ type: 'quadrotor', position: [50, -60, 70] }));
  const other = await openTab(browser);
  await waitForAgents(other.page, [id], 10_000).catch(async (err: Error) => {
    const seen = await other.page.evaluate(() => ({ agents: window.__cam.agents().map((a) => `${a.id}@${a.ownerId}`), events: window.__cam.events().map((e) => e.text) }));
    const mine = await page.evaluate(() => ({ status: window.__cam.status(), events: window.__cam.events().map((e) => e.text) }));
    throw new Error(`${err.message}\nother tab: ${JSON.stringify(seen)}\nthis tab: ${JSON.stringify(mine)}`);
  });
  expect(routes.length).toBeGreaterThan(0);

  // Cut both directions at once, as a network failure would.
  const cut = routes[routes.length - 1];
  await cut.server.close({ code: 4000, reason: 'cut by the test' });
  await cut.page.close({ code: 4000, reason: 'cut by the test' });
  await page.waitForFunction(() => window.__cam.events().some((e) => e.kind === 'connection' && e.text.startsWith('reconnecting')), undefined, { ...POLL, timeout: 10_000 });
  await page.waitForFunction(() => window.__cam.connected() === true, undefined, { ...POLL, timeout: 30_000 });
  expect(routes.length).toBeGreaterThan(1);

  // Still ours, still in the world, and still obeying commands sent by the other tab.
  expect(await agent(page, id)).toMatchObject({ owned: true, ownerId });
  expect(await agent(other.page, id)).toMatchObject({ ownerId });
  await other.page.evaluate((agentId) => window.__cam.command(agentId, { kind: 'waypoints', waypoints: [[250, 100, 80]], speed: 10 }), id);
  await other.page.waitForFunction(
    (agentId) => {
      const a = window.__cam.agents().find((x) => x.id === agentId);
      return !!a && a.mode === 'waypoint' && a.position[0] > 60;
    },
    id,
    { ...POLL, timeout: 15_000 },
  );
  await context.close();
  await other.context.close();
});
