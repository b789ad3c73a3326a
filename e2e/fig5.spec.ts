import { expect, test, type Page, type TestInfo } from '@playwright/test';
import { POLL } from './helpers';
import { startOwnHub, stopProcess, type Proc } from './own-hub';
import { clickGround, selectRows, spawnFromPanel, type V3 } from './ui';

// The paper's Fig. 5 from a browser alone, on a hub run as `npm start` runs it (embedded convoy
// and SAR services): six air taxis and four quadrotors spawned from the Spawn panel, the convoy
// formed in the Convoy panel with a route drawn over the ballpark, the SAR area drawn in the SAR
// panel on the route ahead with the four quadrotors tasked. The tab shows the zone, the units'
// search tracks and the rerouted route; no convoy member enters the area while it is closed.
// Screenshots at the paper's four moments: (a) the convoy en route, (b) the area closed and the
// route replanned, (c) the convoy passing the area while the quadrotors search, (d) past it.

const START: V3 = [-1500, -880, 300]; // 1.74 km south-west of the ballpark, on the line through it
const END: V3 = [1100, 650, 300];
const RADIUS_M = 200;
const SPEED = 45;

async function shot(page: Page, testInfo: TestInfo, moment: string): Promise<void> {
  // Overview from the south-west over the ballpark (the camera is not part of the experiment).
  await page.evaluate(() => window.__cam.view([-900, -2300, 1900], [0, 0, 80]));
  await page.waitForFunction((n) => window.__cam.stats().frames > n + 1, await page.evaluate(() => window.__cam.stats().frames), { ...POLL, timeout: 10_000 });
  // Kept as files in the test's output folder (test-results/e2e/…/fig5-a.png …) and attached to the report.
  const path = testInfo.outputPath(`fig5-${moment}.png`);
  await page.screenshot({ path });
  await testInfo.attach(`fig5-${moment}`, { path, contentType: 'image/png' });
}

/** The map from above, framed on the strip between the left and right panels. */
async function mapView(page: Page, centre: [number, number]): Promise<void> {
  await page.evaluate(([x, y]) => window.__cam.view([x, y - 1, 3400], [x, y, 0]), centre);
}

test('Fig. 5 through the UI: a convoy over the ballpark reroutes around a SAR area the quadrotors search', async ({ browser }, testInfo) => {
  test.setTimeout(200_000);
  const t0 = Date.now();
  const mark = (what: string) => console.log(`[fig5 +${((Date.now() - t0) / 1000).toFixed(1)} s] ${what}`);
  let hub: Proc | undefined;
  const context = await browser.newContext();
  try {
    const own = await startOwnHub({ workers: 0, services: true });
    hub = own.hub;
    mark('hub and embedded services ready');
    const page = await context.newPage();
    page.on('pageerror', (err) => console.error(`[page error] ${err.message}`));
    await page.goto(`${own.url}/?maxFps=10`);
    await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });

    // Six air taxis and four quadrotors from the Spawn panel.
    await spawnFromPanel(page, 'vtol', 6, START);
    await spawnFromPanel(page, 'quadrotor', 4, [0, -420, 40]);
    await page.waitForFunction(() => window.__cam.agents().filter((a) => a.owned).length === 10, undefined, { ...POLL, timeout: 20_000 });
    const taxis = await selectRows(page, 'vtol', 6);

    // The convoy panel: route over the ballpark to the north-east, at 300 m, 45 m/s.
    const panel = page.getByTestId('convoy-panel');
    await expect(panel.getByTestId('convoy-members')).toContainText('6 selected');
    await panel.getByTestId('convoy-altitude').fill(String(START[2]));
    await mapView(page, [-200, -120]);
    await panel.getByTestId('convoy-draw').click();
    await clickGround(page, [0, 0]);
    await mapView(page, [550, 325]);
    await clickGround(page, END, true);
    await expect(panel.getByTestId('convoy-route-info')).toHaveText('2 waypoints');
    await panel.getByTestId('convoy-speed').fill(String(SPEED));
    await panel.getByTestId('convoy-start').click();
    await expect(panel.getByTestId('convoy-message')).toContainText('started');
    const convoyId = (await page.evaluate(() => window.__cam.convoys()[0]?.id))!;
    expect(convoyId).toBeTruthy();
    const plan0 = (await page.evaluate((id) => window.__cam.convoys().find((c) => c.id === id)!, convoyId))!;
    expect(plan0.members.sort()).toEqual([...taxis].sort());
    const start = plan0.nominalRoute[0];
    const dir = [END[0] - start[0], END[1] - start[1]];
    const len = Math.hypot(dir[0], dir[1]);
    const u = [dir[0] / len, dir[1] / len];
    const alongPark = -start[0] * u[0] - start[1] * u[1];
    const along = async () =>
      page.evaluate(([id, s, v]) => {
        const p = window.__cam.convoys().find((c) => c.id === id)!;
        const l = window.__cam.agents().find((a) => a.id === p.leaderId)!;
        return (l.position[0] - s[0]) * v[0] + (l.position[1] - s[1]) * v[1];
      }, [convoyId, start, u] as const);

    // In-page recorder: each member's clearance from every active circular zone, every 100 ms.
    await page.evaluate((id) => {
      const rec = { samples: 0, whileActive: 0, minClearance: Infinity, worst: '' };
      (window as unknown as { __fig5: typeof rec }).__fig5 = rec;
      setInterval(() => {
        const cam = window.__cam;
        const plan = cam.convoys().find((c) => c.id === id);
        if (!plan) return;
        const members = new Set(plan.members);
        const agents = cam.agents().filter((a) => members.has(a.id));
        rec.samples++;
        for (const z of cam.zones()) {
          if (!z.active || z.area.kind !== 'circle') continue;
          rec.whileActive++;
          const c = cam.toEnu(z.area.center);
          for (const a of agents) {
            if (a.position[2] < z.floor || a.position[2] > z.ceiling) continue;
            const clearance = Math.hypot(a.position[0] - c[0], a.position[1] - c[1]) - z.area.radius;
            if (clearance < rec.minClearance) {
              rec.minClearance = clearance;
              rec.worst = `${a.id} at [${a.position.map((v) => Math.round(v)).join(', ')}], ${clearance.toFixed(1)} m from the edge of ${z.id}`;
            }
          }
        }
      }, 100);
    }, convoyId);

    // (a) en route: every member in convoy mode, the leader under way along the route.
    await page.waitForFunction((m) => m.every((id) => window.__cam.agents().find((a) => a.id === id)?.mode === 'convoy'), taxis, { ...POLL, timeout: 15_000 });
    await expect.poll(along, { timeout: 20_000 }).toBeGreaterThan(60);
    mark('(a) convoy en route');
    await shot(page, testInfo, 'a');

    // The SAR operator: select the four quadrotors, draw the area over the ballpark ahead of the convoy.
    const quads = await selectRows(page, 'quadrotor', 4);
    const sar = page.getByTestId('sar-panel');
    await expect(sar.getByTestId('sar-use-selected')).toBeChecked();
    await mapView(page, [0, 0]);
    await sar.getByTestId('sar-pick').click();
    const box = (await page.locator('#view').boundingBox())!;
    const c = (await page.evaluate(() => window.__cam.project([0, 0, 0])))!;
    const e = (await page.evaluate((r) => window.__cam.project([r, 0, 0]), RADIUS_M))!;
    await page.mouse.move(box.x + c[0], box.y + c[1]);
    await page.mouse.down();
    await page.mouse.move(box.x + (c[0] + e[0]) / 2, box.y + c[1], { steps: 3 });
    await page.mouse.move(box.x + e[0], box.y + e[1], { steps: 3 });
    await page.mouse.up();
    await sar.getByTestId('sar-radius').fill(String(RADIUS_M));
    await sar.getByTestId('sar-minutes').fill('10');
    await sar.getByTestId('sar-name').fill('Person reported at Oracle Park');
    const leaderAhead = alongPark - (await along());
    expect(leaderAhead, 'the area is ahead of the convoy, beyond the buffer').toBeGreaterThan(RADIUS_M + 400);
    await sar.getByTestId('sar-announce').click();
    const announced = /^(?:Announced )?(sar-[\w-]+)(?:; waiting| active:)/;
    await expect(sar.getByTestId('sar-message')).toHaveText(announced);
    const opId = (await sar.getByTestId('sar-message').textContent())!.match(announced)![1];

    // (b) the embedded SAR service closes the area and tasks the four quadrotors; the convoy service replans.
    await page.waitForFunction((id) => {
      const op = window.__cam.operations().find((o) => o.id === id);
      return op?.status === 'active' && window.__cam.zones().some((z) => z.id === id && z.active);
    }, opId, { ...POLL, timeout: 15_000 });
    const op = (await page.evaluate((id) => window.__cam.operations().find((o) => o.id === id)!, opId))!;
    expect(op.units?.sort(), 'the SAR service tasks the quadrotors spawned in the panel').toEqual([...quads].sort());
    await page.waitForFunction(([id, cid]) => {
      const p = window.__cam.convoys().find((x) => x.id === cid);
      const drawn = window.__cam.drawn();
      return !!p && p.status === 'rerouted' && !!p.avoiding?.includes(id) && drawn.zones.includes(id) && drawn.operations.includes(id) && drawn.convoys.some((x) => x.id === cid && x.routePoints > p.nominalRoute.length - 1);
    }, [opId, convoyId] as const, { ...POLL, timeout: 15_000 });
    await page.waitForFunction(() => window.__cam.drawn().searchTracks === 4, undefined, { ...POLL, timeout: 15_000 });
    const tracks = await page.evaluate(() => window.__cam.searchTracks());
    expect(tracks.map((t) => t.unitId).sort()).toEqual([...quads].sort());
    const centre = await page.evaluate((a) => window.__cam.toEnu(a), op.area.kind === 'circle' ? op.area.center : { lat: 0, lon: 0 });
    expect(Math.hypot(centre[0], centre[1]), 'the area is where it was drawn: on the ballpark').toBeLessThan(10);
    // Search tracks cover the area: their waypoints lie within it, give or take a sensor swath (40 m) at the rim.
    for (const t of tracks) for (const w of t.waypoints) expect(Math.hypot(w[0] - centre[0], w[1] - centre[1]), 'search waypoints lie in the area').toBeLessThan(RADIUS_M + 40);
    mark(`(b) ${opId} active, convoy rerouted`);
    await shot(page, testInfo, 'b');

    // (c) the leader abreast of the area, the quadrotors searching it.
    await expect.poll(along, { timeout: 60_000, intervals: [250] }).toBeGreaterThan(alongPark);
    await page.waitForFunction((q) => q.every((id) => window.__cam.agents().find((a) => a.id === id)?.mode === 'waypoint'), quads, { ...POLL, timeout: 10_000 });
    mark('(c) convoy passing the area');
    await shot(page, testInfo, 'c');

    // (d) past the area and back towards the nominal route; nobody entered the area while it was closed.
    await expect.poll(along, { timeout: 60_000, intervals: [250] }).toBeGreaterThan(alongPark + RADIUS_M + 300);
    mark('(d) convoy past the area');
    await shot(page, testInfo, 'd');
    const rec = await page.evaluate(() => (window as unknown as { __fig5: { samples: number; whileActive: number; minClearance: number; worst: string } }).__fig5);
    expect(rec.whileActive, 'the recorder saw the zone active').toBeGreaterThan(50);
    expect(rec.minClearance, `no convoy member inside the area (closest: ${rec.worst})`).toBeGreaterThan(0);
    mark(`min clearance ${rec.minClearance.toFixed(1)} m over ${rec.samples} samples`);
  } finally {
    await context.close();
    await stopProcess(hub);
  }
});
