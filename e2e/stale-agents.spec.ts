import { expect, test } from '@playwright/test';
import { openTab, POLL, waitForAgents } from './helpers';

// Agents a tab gets no states for (outside the region it asks states for) stay in its list, are
// drawn as dimmed markers at their last pose and can still be picked and selected; when the camera
// brings the region to them, their states flow and they are drawn live again: with the full model
// from near, with the far model (level of detail) from afar, pickable either way.

const FAR: [number, number, number] = [14_000, 14_000, 120]; // well outside a region around the ballpark

test('an agent outside the region is listed, drawn as not live and pickable; it turns live when the camera goes there', async ({ browser }) => {
  const a = await openTab(browser);
  const b = await openTab(browser);
  const far = await a.page.evaluate((p) => window.__cam.spawn({ type: 'vtol', position: p, name: 'far away' }), FAR);
  const near = await a.page.evaluate(() => window.__cam.spawn({ type: 'vtol', position: [0, -160, 140], name: 'near' }));

  // B looks at the ballpark: it knows both (announcements reach everyone), but only the near one is live.
  await waitForAgents(b.page, [far, near], 20_000);
  const liveness = () => b.page.evaluate(([f, n]) => Object.fromEntries(window.__cam.agents().filter((x) => x.id === f || x.id === n).map((x) => [x.id === f ? 'far' : 'near', x.live])), [far, near] as const);
  // Three seconds without a state make an agent stale; `near` keeps getting its 10 Hz states.
  await expect.poll(liveness, { timeout: 20_000, intervals: [200] }).toEqual({ far: false, near: true });
  await b.page.waitForFunction(() => window.__cam.stats().agentsLive === window.__cam.stats().agentsDrawn - 1, undefined, { ...POLL, timeout: 10_000 });
  expect((await b.page.evaluate(() => window.__cam.stats())).agentsDrawn).toBe(2);

  // In A, which simulates both, both are live wherever its camera looks.
  expect((await a.page.evaluate(() => window.__cam.agents())).map((x) => x.live)).toEqual([true, true]);

  // Selectable from the list (the hook), and inspectable, though no state comes for it.
  await b.page.evaluate((id) => window.__cam.select([id]), far);
  expect(await b.page.evaluate(() => window.__cam.selected())).toEqual([far]);
  expect((await b.page.evaluate((id) => window.__cam.inspect(id), far))?.id).toBe(far);

  // Pickable on the canvas: look at its last pose from nearby, click where it is drawn. The camera
  // move also sends B's region there (after the view settles), so its states come back.
  await b.page.evaluate(() => window.__cam.select([]));
  await b.page.evaluate((p) => window.__cam.view([p[0] - 60, p[1] - 220, p[2] + 60], p), FAR);
  const at = await b.page.evaluate((id) => window.__cam.screenPosition(id), far);
  expect(at, 'the far agent is drawn on screen').toBeDefined();
  const box = (await b.page.locator('#view').boundingBox())!;
  await b.page.mouse.click(box.x + at![0], box.y + at![1]);
  await b.page.waitForFunction((id) => window.__cam.selected().includes(id), far, { ...POLL, timeout: 10_000 });

  // Its states follow the region to it: live again, and the one left behind is not.
  await expect.poll(liveness, { timeout: 20_000, intervals: [200] }).toEqual({ far: true, near: false });

  // Level of detail: from about 230 m it is drawn large enough for its full model; from 3 km with the
  // far model, still live, and still picked by a click where it is drawn.
  await b.page.waitForFunction(() => window.__cam.stats().agentsFull === 1, undefined, { ...POLL, timeout: 10_000 });
  await b.page.evaluate(() => window.__cam.select([]));
  await b.page.evaluate((p) => window.__cam.view([p[0] - 600, p[1] - 2900, p[2] + 800], p), FAR);
  await b.page.waitForFunction(() => window.__cam.stats().agentsFull === 0 && window.__cam.stats().agentsLive === 1, undefined, { ...POLL, timeout: 10_000 });
  const small = await b.page.evaluate((id) => window.__cam.screenPosition(id), far);
  expect(small, 'the far agent is drawn on screen from 3 km').toBeDefined();
  await b.page.mouse.click(box.x + small![0], box.y + small![1]);
  await b.page.waitForFunction((id) => window.__cam.selected().includes(id), far, { ...POLL, timeout: 10_000 });
  await a.context.close();
  await b.context.close();
});
