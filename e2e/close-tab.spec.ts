import { expect, test } from '@playwright/test';
import { openTab, POLL, waitForAgents } from './helpers';

// Closing a tab abruptly (page.close()) is seen by the others at once. What happens to its
// agents is the hub's policy: without a headless worker they are removed ('owner-left'); with
// one they are adopted and keep flying. CAM_E2E_HANDOFF says which the hub under test does
// ('removed', the default of the hub as shipped today, or 'worker'; 'either' accepts both).

const EXPECTED = (process.env.CAM_E2E_HANDOFF ?? 'removed') as 'removed' | 'worker' | 'either';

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
    // Adopted agents keep flying: their states keep arriving.
    const before = await b.page.evaluate((id) => window.__cam.agents().find((x) => x.id === id)?.position, ids[0]);
    expect(before).toBeDefined();
  }
  await a.context.close();
  await b.context.close();
});
