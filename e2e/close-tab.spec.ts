import { expect, test } from '@playwright/test';
import { openTab, POLL, waitForAgents } from './helpers';

// Closing a tab (page.close()) is seen by the others at once: the tab says a clean goodbye on
// pagehide, so the hub does not wait out the grace period of a lost connection. What happens to
// its agents is the hub's policy: with a headless worker (`npm start` embeds one) they are adopted
// and keep flying; without one (CAM_WORKERS=0) they are removed ('owner-left'). CAM_E2E_HANDOFF
// says which the hub under test does: 'worker' (default), 'removed', or 'either'.

const EXPECTED = (process.env.CAM_E2E_HANDOFF ?? 'worker') as 'removed' | 'worker' | 'either';

test('a closed tab is seen by the others at once', async ({ browser }) => {
  const a = await openTab(browser);
  const b = await openTab(browser);
  const ids = await a.page.evaluate(async () => [await window.__cam.spawn({ type: 'vtol' }), await window.__cam.spawn({ type: 'quadrotor' }), await window.__cam.spawn({ type: 'quadrotor' })]);
  await waitForAgents(b.page, ids, 2_000);

  const t0 = Date.now();
  await a.page.close();
  const outcome = await b.page.waitForFunction(
    (want) => {
      const seen = new Map(window.__cam.agents().map((x) => [x.id, x]));
      if (want.every((id) => !seen.has(id))) return 'removed';
      if (want.every((id) => seen.get(id)?.ownerKind === 'worker')) return 'worker';
      return false;
    },
    ids,
    { ...POLL, timeout: 5_000 },
  );
  const elapsed = Date.now() - t0;
  const result = (await outcome.jsonValue()) as 'removed' | 'worker';
  expect(elapsed, 'the other tab noticed within 2 s').toBeLessThan(2_000);
  if (EXPECTED !== 'either') expect(result).toBe(EXPECTED);

  if (result === 'removed') {
    const events = await b.page.evaluate(() => window.__cam.events().map((e) => e.text));
    for (const id of ids) expect(events.some((t) => t.includes(`(${id}) removed (owner-left)`))).toBe(true);
  } else {
    // Adopted: owned by a worker now, and still flying — a command sent from the other tab moves it.
    const adopted = await b.page.evaluate((id) => window.__cam.agents().find((x) => x.id === id), ids[0]);
    expect(adopted).toMatchObject({ ownerKind: 'worker', owned: false });
    expect(adopted!.ownerId).not.toBe(a.ownerId);
    const events = await b.page.evaluate(() => window.__cam.events().map((e) => e.text));
    expect(events.some((t) => t.includes(`→ ${adopted!.ownerId} (owner-left)`))).toBe(true);
    const start = adopted!.position;
    const target: [number, number, number] = [start[0] + 200, start[1], start[2]];
    await b.page.evaluate(([id, wp]) => window.__cam.command(id, { kind: 'waypoints', waypoints: [wp], speed: 20 }), [ids[0], target] as const);
    await b.page.waitForFunction(
      ([id, x0]) => {
        const it = window.__cam.agents().find((x) => x.id === id);
        return !!it && it.mode === 'waypoint' && it.position[0] > x0 + 20;
      },
      [ids[0], start[0]] as const,
      { ...POLL, timeout: 15_000 },
    );
  }
  await a.context.close();
  await b.context.close();
});
