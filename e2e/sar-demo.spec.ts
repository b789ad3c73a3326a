import { execFileSync, spawn, type ChildProcess } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { expect, test, type Page } from '@playwright/test';
import { hubUrl, openTab, POLL } from './helpers';

// The Oracle Park demo in a browser: the convoy and SAR services run as their own process
// (`cam services`), the demo scenario runs live in another (`cam run --external-services`, its
// scripted SAR event removed), and an operator draws a SAR area on the convoy's route ahead in
// the web app's panel. The SAR service activates it and closes the airspace, the convoy service
// replans, and the tab shows the zone, the units' search tracks and both routes. The convoy must
// never enter the area while it is closed and must fly on past it; ending the operation from the
// panel lifts the zone and brings the convoy back to its nominal route.

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const CAM = 'packages/services/bin/cam.mjs';
/** Live scenario length, s: long enough for the convoy to pass the area, short enough to end by itself (it then removes its agents). */
const DURATION_S = 60;
const AHEAD_M = 1_000; // where the area is put: this far along the route ahead of the leader
const RADIUS_M = 150;

interface Proc {
  name: string;
  child: ChildProcess;
  output: string[];
  exited: Promise<number | string | null>;
}

/** A service token signed with this machine's hub key (the hub under test reads the same key): services and `cam run` say Hello as services. */
function serviceToken(): string {
  return execFileSync(process.execPath, [CAM, 'token', '--role', 'service', '--sub', 'e2e-services', '--ttl', '1h'], { cwd: ROOT }).toString().trim();
}

function startCam(name: string, args: string[]): Proc {
  const child = spawn(process.execPath, [CAM, ...args], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, CAM_TOKEN: serviceToken() } });
  const output: string[] = [];
  const keep = (d: Buffer) => {
    for (const line of d.toString().split('\n')) if (line.trim()) output.push(line);
    if (output.length > 200) output.splice(0, output.length - 200);
  };
  child.stdout?.on('data', keep);
  child.stderr?.on('data', keep);
  const exited = new Promise<number | string | null>((resolve) => child.once('exit', (code, signal) => resolve(code ?? signal)));
  return { name, child, output, exited };
}

function tail(p: Proc): string {
  return `${p.name} output:\n${p.output.slice(-30).join('\n')}`;
}

function waitForLine(p: Proc, pattern: RegExp, timeoutMs: number): Promise<void> {
  return new Promise((resolve, reject) => {
    const check = (d: Buffer) => {
      if (pattern.test(d.toString())) finish();
    };
    const timer = setTimeout(() => fail(new Error(`${p.name}: no line matching ${pattern} within ${timeoutMs} ms\n${tail(p)}`)), timeoutMs);
    const onExit = (code: number | null) => fail(new Error(`${p.name} exited (${code}) before printing ${pattern}\n${tail(p)}`));
    const cleanup = () => {
      clearTimeout(timer);
      p.child.stderr?.off('data', check);
      p.child.stdout?.off('data', check);
      p.child.off('exit', onExit);
    };
    const finish = () => {
      cleanup();
      resolve();
    };
    const fail = (err: Error) => {
      cleanup();
      reject(err);
    };
    if (p.output.some((l) => pattern.test(l))) return finish();
    p.child.stderr?.on('data', check);
    p.child.stdout?.on('data', check);
    p.child.once('exit', onExit);
  });
}

async function stop(p: Proc | undefined): Promise<void> {
  if (!p || p.child.exitCode !== null || p.child.signalCode !== null) return;
  p.child.kill('SIGTERM');
  const timer = setTimeout(() => p.child.kill('SIGKILL'), 5_000);
  await p.exited;
  clearTimeout(timer);
}

type V3 = [number, number, number];

/** Starts an in-page recorder: every 100 ms, each convoy member's clearance from every active circular zone. */
async function startRecorder(page: Page, convoyId: string): Promise<void> {
  await page.evaluate((id) => {
    const rec = { samples: 0, whileActive: 0, minClearance: Infinity, worst: '', leader: [] as { t: number; p: [number, number, number] }[] };
    (window as unknown as { __sarRec: typeof rec }).__sarRec = rec;
    const t0 = performance.now();
    setInterval(() => {
      const cam = window.__cam;
      const plan = cam.convoys().find((c) => c.id === id);
      if (!plan) return;
      const members = new Set(plan.members);
      const agents = cam.agents().filter((a) => members.has(a.id));
      rec.samples++;
      const leader = agents.find((a) => a.id === plan.leaderId);
      if (leader) rec.leader.push({ t: performance.now() - t0, p: leader.position });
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
}

function readRecorder(page: Page) {
  return page.evaluate(() => (window as unknown as { __sarRec: { samples: number; whileActive: number; minClearance: number; worst: string; leader: { t: number; p: [number, number, number] }[] } }).__sarRec);
}

test('an operator draws a SAR area in the panel; the convoy reroutes around it and flies on', async ({ browser }, testInfo) => {
  test.setTimeout(150_000);
  const url = hubUrl();
  const t0 = Date.now();
  const mark = (what: string) => console.log(`[sar-demo +${((Date.now() - t0) / 1000).toFixed(1)} s] ${what}`);
  const scenario = JSON.parse(readFileSync(`${ROOT}/scenarios/oracle-park-sar.json`, 'utf8')) as { duration: number; events: unknown[] };
  scenario.events = []; // the operator announces the operation from the browser instead
  scenario.duration = DURATION_S;
  const scenarioFile = testInfo.outputPath('oracle-park-live.json');
  const reportFile = testInfo.outputPath('report.json');
  writeFileSync(scenarioFile, JSON.stringify(scenario));

  let services: Proc | undefined;
  let run: Proc | undefined;
  let context: Awaited<ReturnType<typeof openTab>>['context'] | undefined;
  try {
    services = startCam('cam services', ['services', '--hub', url, '--scenario', scenarioFile, '--id', 'e2e-services']);
    const [tab] = await Promise.all([openTab(browser), waitForLine(services, /cam services: ready on/, 45_000)]);
    context = tab.context;
    const { page } = tab;
    run = startCam('cam run', ['run', scenarioFile, '--hub', url, '--external-services', '--quiet', '--out', reportFile]);
    const runEndsBy = Date.now() + (DURATION_S + 25) * 1000; // start-up, the scenario, removing its agents
    const runner = run;

    // The convoy is in the world and flying (the services adopted its plan).
    await page
      .waitForFunction(() => {
        const plan = window.__cam.convoys().find((c) => c.id === 'convoy-1');
        const ids = new Set(window.__cam.agents().map((a) => a.id));
        if (!plan || !plan.members.every((m) => ids.has(m)) || !['sar-1', 'sar-2', 'sar-3', 'sar-4'].every((u) => ids.has(u))) return false;
        // Two seconds of states on the way (80 m at cruise speed): every subscriber, the SAR
        // service too, knows where the quadrotors are before an operation can ask for them.
        const leader = window.__cam.agents().find((a) => a.id === plan.leaderId)!;
        const [a, b] = plan.nominalRoute;
        const len = Math.hypot(b[0] - a[0], b[1] - a[1]);
        return ((leader.position[0] - a[0]) * (b[0] - a[0]) + (leader.position[1] - a[1]) * (b[1] - a[1])) / len > 80;
      }, undefined, { ...POLL, timeout: 45_000 })
      .catch((err: Error) => {
        throw new Error(`${err.message}\n${tail(runner)}`);
      });
    await startRecorder(page, 'convoy-1');
    mark('convoy flying');

    // Where the area goes: AHEAD_M along the first leg of the nominal route, ahead of the leader.
    const { leader, start, dir } = await page.evaluate(() => {
      const plan = window.__cam.convoys().find((c) => c.id === 'convoy-1')!;
      const l = window.__cam.agents().find((a) => a.id === plan.leaderId)!;
      const [a, b] = plan.nominalRoute;
      const len = Math.hypot(b[0] - a[0], b[1] - a[1]);
      return { leader: l.position, start: a, dir: [(b[0] - a[0]) / len, (b[1] - a[1]) / len] as [number, number] };
    });
    const along = (p: readonly number[]) => (p[0] - start[0]) * dir[0] + (p[1] - start[1]) * dir[1];
    const sCenter = along(leader) + AHEAD_M;
    const target: V3 = [start[0] + dir[0] * sCenter, start[1] + dir[1] * sCenter, 0];

    // The operator: look at the spot, draw the area (press on the centre, drag out a radius), then
    // type the exact radius, a window and a name, and announce.
    await page.evaluate(([x, y]) => window.__cam.view([x - 300, y - 1500, 1100], [x, y, 0]), target);
    const canvas = await page.locator('#view').boundingBox();
    if (!canvas) throw new Error('the canvas has no box');
    const at = async (p: V3) => {
      const s = await page.evaluate((q) => window.__cam.project(q), p);
      if (!s) throw new Error(`[${p.join(', ')}] is off screen`);
      return { x: canvas.x + s[0], y: canvas.y + s[1] };
    };
    const sar = page.getByTestId('sar-panel');
    await sar.getByTestId('sar-pick').click();
    const c = await at(target);
    const edge = await at([target[0] + 200, target[1], 0]);
    await page.mouse.move(c.x, c.y);
    await page.mouse.down();
    await page.mouse.move((c.x + edge.x) / 2, (c.y + edge.y) / 2, { steps: 3 });
    await page.mouse.move(edge.x, edge.y, { steps: 3 });
    await page.mouse.up();
    const east = Number(await sar.getByTestId('sar-east').inputValue());
    const north = Number(await sar.getByTestId('sar-north').inputValue());
    expect(Math.hypot(east - target[0], north - target[1]), 'the pressed point is the centre').toBeLessThan(8);
    expect(Math.abs(Number(await sar.getByTestId('sar-radius').inputValue()) - 200), 'the drag sets the radius').toBeLessThan(12);
    await expect(sar.getByTestId('sar-latlon')).toHaveText(/^37\.\d{5}, -122\.\d{5}$/);
    await sar.getByTestId('sar-radius').fill(String(RADIUS_M));
    await sar.getByTestId('sar-minutes').fill('10');
    await sar.getByTestId('sar-name').fill('Person overboard, e2e');
    const announcedAt = Date.now();
    await sar.getByTestId('sar-announce').click();
    // "Announced <id>; waiting…", soon replaced by "<id> active: …" once the service answers.
    const announced = /^(?:Announced )?(sar-[\w-]+)(?:; waiting| active:)/;
    await expect(sar.getByTestId('sar-message')).toHaveText(announced);
    const opId = (await sar.getByTestId('sar-message').textContent())!.match(announced)![1];
    mark('announced');

    // The SAR service activates it: units tasked, the zone closed; the tab draws both.
    await page.waitForFunction((id) => {
      const op = window.__cam.operations().find((o) => o.id === id);
      return op?.status === 'active' && window.__cam.zones().some((z) => z.id === id && z.active);
    }, opId, { ...POLL, timeout: 10_000 });
    const activation = Date.now() - announcedAt;
    mark('active');
    const op = (await page.evaluate((id) => window.__cam.operations().find((o) => o.id === id), opId))!;
    expect(op.units?.sort(), "the SAR service tasks the scenario's quadrotors (spawned units mean it had not seen their states)").toEqual(['sar-1', 'sar-2', 'sar-3', 'sar-4']);
    expect(op.area).toMatchObject({ kind: 'circle', radius: RADIUS_M });
    expect(op.name).toBe('Person overboard, e2e');
    const zoneCenter = await page.evaluate((id) => {
      const z = window.__cam.zones().find((x) => x.id === id)!;
      return z.area.kind === 'circle' ? window.__cam.toEnu(z.area.center) : undefined;
    }, opId);
    expect(zoneCenter && Math.hypot(zoneCenter[0] - east, zoneCenter[1] - north), 'the zone is where it was drawn').toBeLessThan(0.5);
    await expect(sar.locator(`li[data-op="${opId}"]`)).toHaveAttribute('data-status', 'active');
    await expect(sar.locator(`li[data-op="${opId}"]`)).toContainText('4 units');
    await expect(sar.getByTestId('sar-message')).toHaveText(`${opId} active: 4 units searching, airspace closed`);

    // A rerouted plan arrives, avoiding the zone; the tab draws it beside the nominal route.
    const plan = await page
      .waitForFunction((id) => {
        const p = window.__cam.convoys().find((x) => x.id === 'convoy-1');
        return p && p.status === 'rerouted' && p.avoiding?.includes(id) ? p : undefined;
      }, opId, { ...POLL, timeout: 10_000 })
      .then(async (h) => (await h.jsonValue())!)
      .catch(async (err: Error) => {
        const seen = await page.evaluate(() => ({ convoys: window.__cam.convoys().map(({ nominalRoute: _n, ...c }) => c), zones: window.__cam.zones(), fps: window.__cam.stats().fps }));
        throw new Error(`${err.message}\nthe tab has ${JSON.stringify(seen)}`);
      });
    expect(plan.revision).toBeGreaterThanOrEqual(1);
    mark('rerouted');
    expect(JSON.stringify(plan.route)).not.toEqual(JSON.stringify(plan.nominalRoute));
    const minRouteClearance = Math.min(...plan.route.map((p) => Math.hypot(p[0] - east, p[1] - north)));
    expect(minRouteClearance, 'the new route keeps out of the area').toBeGreaterThan(RADIUS_M);
    await expect
      .poll(() => page.evaluate(() => window.__cam.drawn()), { timeout: 5_000 })
      .toMatchObject({ zones: expect.arrayContaining([opId]), operations: expect.arrayContaining([opId]), convoys: [{ id: 'convoy-1', routePoints: plan.route.length, nominalPoints: plan.nominalRoute.length }] });

    // The units' search tracks (their waypoint commands, seen on the AgentCommand topic) are drawn over the area.
    await expect.poll(() => page.evaluate(() => window.__cam.drawn().searchTracks), { timeout: 5_000 }).toBe(4);
    const tracks = await page.evaluate(() => window.__cam.searchTracks());
    expect(tracks.map((t) => t.unitId).sort()).toEqual(['sar-1', 'sar-2', 'sar-3', 'sar-4']);
    for (const t of tracks) {
      expect(t.operationId).toBe(opId);
      for (const w of t.waypoints) expect(Math.hypot(w[0] - east, w[1] - north)).toBeLessThan(RADIUS_M + 40);
    }

    // One picture of it: the closed area, the units' tracks, nominal and rerouted routes, the convoy.
    await page.evaluate(([x, y]) => window.__cam.view([x - 700, y - 1500, 1500], [x, y, 150]), target);
    await page.waitForFunction((n) => window.__cam.stats().frames > n + 3, await page.evaluate(() => window.__cam.stats().frames), { ...POLL, timeout: 10_000 });
    const shot = testInfo.outputPath('sar-demo.png');
    await page.screenshot({ path: shot });
    await testInfo.attach('sar-demo', { path: shot, contentType: 'image/png' });

    // Every member flies past the area and on along the route.
    const pastAt = Date.now();
    await page
      .waitForFunction(
        ({ ids, start, dir, s }) => {
          const agents = window.__cam.agents().filter((a) => ids.includes(a.id));
          return agents.length === ids.length && agents.every((a) => (a.position[0] - start[0]) * dir[0] + (a.position[1] - start[1]) * dir[1] > s);
        },
        { ids: plan.members, start, dir, s: sCenter + RADIUS_M + 150 },
        { ...POLL, timeout: 45_000 },
      )
      .catch(async (err: Error) => {
        throw new Error(`${err.message}\nconvoy: ${JSON.stringify(await page.evaluate(() => window.__cam.agents().filter((a) => a.id.startsWith('taxi')).map((a) => [a.id, a.mode, a.position.map(Math.round)])))}`);
      });
    const passSeconds = (Date.now() - pastAt) / 1000;
    mark('convoy past the area');

    // Never inside the closed area; and it went around, not through.
    const rec = await readRecorder(page);
    // Software rendering can slow the page's timers to about one a second: still 40 m apart at
    // cruise speed, against an area 300 m across and a route kept 200 m off it.
    expect(rec.whileActive, 'samples taken while the zone was active').toBeGreaterThan(15);
    expect(rec.minClearance, `closest approach: ${rec.worst}`).toBeGreaterThan(0);
    const abeam = rec.leader.filter((x) => Math.abs(along(x.p) - sCenter) < RADIUS_M);
    expect(abeam.length, 'leader samples abeam of the area').toBeGreaterThan(0);
    const offsetFromNominal = Math.max(...abeam.map((x) => Math.abs((x.p[0] - start[0]) * -dir[1] + (x.p[1] - start[1]) * dir[0])));
    expect(offsetFromNominal, 'the leader left the nominal line to pass the area').toBeGreaterThan(RADIUS_M);
    const modes = await page.evaluate((ids) => window.__cam.agents().filter((a) => ids.includes(a.id)).map((a) => a.mode), plan.members);
    expect(new Set(modes)).toEqual(new Set(['convoy']));

    // The operator ends the operation from the panel: the zone is lifted, tracks go, the convoy returns to its nominal route.
    await sar.locator(`li[data-op="${opId}"] [data-testid="sar-end"]`).click();
    await page.waitForFunction((id) => {
      const cam = window.__cam;
      return cam.operations().find((o) => o.id === id)?.status === 'ended' && cam.zones().find((z) => z.id === id)?.active === false && !cam.drawn().zones.includes(id) && cam.drawn().searchTracks === 0;
    }, opId, { ...POLL, timeout: 10_000 });
    await expect(sar.locator(`li[data-op="${opId}"]`)).toHaveAttribute('data-status', 'ended');
    mark('ended');
    const back = await page
      .waitForFunction((rev) => {
        const p = window.__cam.convoys().find((x) => x.id === 'convoy-1');
        return p && p.revision > rev && p.status === 'enroute' && (p.avoiding ?? []).length === 0 ? p : undefined;
      }, plan.revision, { ...POLL, timeout: 10_000 })
      .then(async (h) => (await h.jsonValue())!);
    expect(back.route.at(-1)).toEqual(back.nominalRoute.at(-1));
    mark('back on the nominal route');

    // The live run ends by itself and removes its agents; its own report agrees: nobody intruded.
    const code = await Promise.race([runner.exited, new Promise<string>((r) => setTimeout(() => r('still running'), Math.max(0, runEndsBy - Date.now())))]);
    expect(code, tail(runner)).toBe(0);
    mark('runner exited');
    const report = JSON.parse(readFileSync(reportFile, 'utf8')) as { intrusions: { count: number }; zones: { id: string; minClearance: number | null }[] };
    expect(report.intrusions.count).toBe(0);
    const zone = report.zones.find((z) => z.id === opId);
    expect(zone?.minClearance ?? 0).toBeGreaterThan(0);
    await testInfo.attach('report', { path: reportFile, contentType: 'application/json' });
    console.log(`SAR demo: ${rec.whileActive} samples while active (page at ${await page.evaluate(() => window.__cam.stats().fps)} fps), activation ${activation} ms after the click, convoy past the area ${passSeconds.toFixed(1)} s after the reroute, closest approach ${rec.minClearance.toFixed(1)} m, leader ${offsetFromNominal.toFixed(0)} m off the nominal line abeam, report min clearance ${zone?.minClearance} m`);
  } catch (err) {
    // What the services and the runner said is the best clue to a failure here.
    for (const p of [services, run]) if (p) console.error(tail(p));
    throw err;
  } finally {
    await context?.close().catch(() => undefined);
    await stop(run);
    await stop(services);
  }
});
