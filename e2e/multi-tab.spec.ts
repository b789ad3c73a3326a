import { expect, test } from '@playwright/test';
import { agent, distance, openTab, POLL, waitForAgents } from './helpers';

// Two simulated users in one airspace: what one spawns the other sees, with the right type and
// owner, and a command from the second moves an agent the first one owns and simulates.

test('agents spawned in one tab appear in another within a second, and obey its commands', async ({ browser }) => {
  const a = await openTab(browser);
  const b = await openTab(browser);
  expect(a.ownerId).not.toBe(b.ownerId);

  const vtol = await a.page.evaluate(() => window.__cam.spawn({ type: 'vtol', position: [120, 60, 120] }));
  const quad = await a.page.evaluate(() => window.__cam.spawn({ type: 'quadrotor', position: [-90, 40, 60] }));
  const took = await waitForAgents(b.page, [vtol, quad], 1_000);
  expect(took).toBeLessThan(1_000);

  const seenVtol = await agent(b.page, vtol);
  const seenQuad = await agent(b.page, quad);
  expect(seenVtol).toMatchObject({ type: 'vtol', ownerId: a.ownerId, ownerKind: 'tab', owned: false });
  expect(seenQuad).toMatchObject({ type: 'quadrotor', ownerId: a.ownerId, ownerKind: 'tab', owned: false });
  expect(distance(seenVtol!.position, [120, 60, 120])).toBeLessThan(5);
  expect((await agent(a.page, vtol))?.owned).toBe(true);

  // The second tab commands the first tab's VTOL; the first tab's simulation flies it there.
  const target: [number, number, number] = [420, 300, 130];
  const start = (await agent(a.page, vtol))!.position;
  await b.page.evaluate(([id, wp]) => window.__cam.command(id, { kind: 'waypoints', waypoints: [wp], speed: 25 }), [vtol, target] as const);
  await a.page.waitForFunction(
    ([id, wp, d0]) => {
      const me = window.__cam.agents().find((x) => x.id === id);
      if (!me || me.mode !== 'waypoint') return false;
      const d = Math.hypot(me.position[0] - wp[0], me.position[1] - wp[1], me.position[2] - wp[2]);
      return d < d0 - 30;
    },
    [vtol, target, distance(start, target)] as const,
    { ...POLL, timeout: 10_000 },
  );
  // ...and the second tab sees it move too, from the states the first one publishes.
  await b.page.waitForFunction(
    ([id, wp, d0]) => {
      const it = window.__cam.agents().find((x) => x.id === id);
      return !!it && it.mode === 'waypoint' && Math.hypot(it.position[0] - wp[0], it.position[1] - wp[1], it.position[2] - wp[2]) < d0 - 30;
    },
    [vtol, target, distance(start, target)] as const,
    { ...POLL, timeout: 10_000 },
  );

  // Refusals come back with the hub's reason, naming the field.
  const unknown = await b.page.evaluate(() => window.__cam.command('no-such-agent', { kind: 'hold' }).then(() => 'accepted', (e: Error) => e.message));
  expect(unknown).toContain("agentId: no agent 'no-such-agent'");
  const invalid = await b.page.evaluate(([id]) => window.__cam.command(id, { kind: 'takeoff', altitude: -5 }).then(() => 'accepted', (e: Error) => e.message), [quad] as const);
  expect(invalid).toMatch(/^AgentCommand: command\.altitude: /);

  await a.context.close();
  await b.context.close();
});
