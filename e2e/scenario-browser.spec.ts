import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { expect, test } from '@playwright/test';
import { POLL } from './helpers';
import { startOwnHub, stopProcess, type Proc } from './own-hub';

// Scenarios from the browser on a hub run as `npm start` runs it (embedded services): the panel
// lists the server's scenarios; a bad file's problems are shown with line and field; an uploaded
// scenario runs live on the hub and keeps running after the tab that started it has closed; its
// scripted SAR operation is handled by the embedded SAR service (no second one beside it), which
// tasks the scenario's own quadrotors.

const ROOT = fileURLToPath(new URL('..', import.meta.url));

test('a scenario started from the browser runs on the hub after the tab closes; a bad file shows its errors', async ({ browser }) => {
  test.setTimeout(150_000);
  let hub: Proc | undefined;
  const contexts: Awaited<ReturnType<typeof browser.newContext>>[] = [];
  const open = async (url: string) => {
    const context = await browser.newContext();
    contexts.push(context);
    const page = await context.newPage();
    page.on('pageerror', (err) => console.error(`[page error] ${err.message}`));
    await page.goto(`${url}/?maxFps=10`);
    await page.waitForFunction(() => window.__cam?.connected() === true, undefined, { ...POLL, timeout: 45_000 });
    return { context, page };
  };
  try {
    const own = await startOwnHub({ workers: 0, services: true });
    hub = own.hub;
    const first = await open(own.url);
    const panel = first.page.getByTestId('scenario-panel');

    // The server's scenarios folder, listed and checked.
    await expect(panel.getByTestId('scenario-pick').locator('option[value="oracle-park-sar.json"]')).toHaveCount(1);
    const listed = await first.page.evaluate(() => window.__cam.scenarios());
    expect(listed.find((s) => s.file === 'oracle-park-sar.json')).toMatchObject({ name: 'Oracle Park search and rescue', agents: 10, convoys: 1 });

    // A bad upload: the problems carry the file's line and column and the field path; nothing starts.
    const scenario = JSON.parse(readFileSync(`${ROOT}/scenarios/oracle-park-sar.json`, 'utf8')) as Record<string, unknown> & { events: { at: number }[]; convoys: { speed: number }[] };
    const bad = JSON.stringify({ ...scenario, duration: -5 }, null, 2);
    const badLine = bad.split('\n').findIndex((l) => l.includes('"duration"')) + 1;
    await panel.getByTestId('scenario-upload').setInputFiles({ name: 'broken.json', mimeType: 'application/json', buffer: Buffer.from(bad) });
    await expect(panel.getByTestId('scenario-issues').locator('li')).toHaveCount(1);
    await expect(panel.getByTestId('scenario-issues')).toContainText(`broken.json:${badLine}:`);
    await expect(panel.getByTestId('scenario-issues')).toContainText('duration:');
    await expect(panel.getByTestId('scenario-message')).toContainText('broken.json is invalid');

    // A good upload: the Oracle Park demo with its SAR event after 4 s, two minutes long.
    scenario.events[0].at = 4;
    scenario.duration = 120;
    scenario.name = 'Oracle Park from the browser';
    await panel.getByTestId('scenario-upload').setInputFiles({ name: 'oracle-quick.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(scenario, null, 2)) });
    await expect(panel.getByTestId('scenario-message')).toContainText('Started Oracle Park from the browser');
    await expect(panel.getByTestId('scenario-issues').locator('li')).toHaveCount(0);
    await first.page.waitForFunction(() => ['taxi-1', 'sar-1'].every((id) => window.__cam.agents().some((a) => a.id === id)), undefined, { ...POLL, timeout: 30_000 });
    const runner = (await first.page.evaluate(() => window.__cam.agents().find((a) => a.id === 'taxi-1')!))!;
    expect(runner.ownerId).toBe('cam-run-oracle-park-from-the-browser');
    // The same scenario again while it runs is refused (its runner's identity is taken).
    const text = JSON.stringify(scenario);
    const again = await first.page.evaluate((t) => window.__cam.startScenario({ name: 'again.json', text: t }).then((r) => r.status, (e: Error) => e.message), text);
    expect(again).toMatch(/^scenario 'Oracle Park from the browser' is already running \(run run-1\)/);

    // The starting tab closes; a new one finds the run going on.
    await first.context.close();
    const second = await open(own.url);
    const runs = await second.page.evaluate(() => window.__cam.scenarioRuns());
    expect(runs.find((r) => r.name === 'Oracle Park from the browser')?.status).toBe('running');
    const p0 = (await second.page.evaluate(() => window.__cam.agents().find((a) => a.id === 'taxi-1')!.position))!;
    await second.page.waitForFunction((p) => {
      const a = window.__cam.agents().find((x) => x.id === 'taxi-1');
      return !!a && Math.hypot(a.position[0] - p[0], a.position[1] - p[1]) > 150;
    }, p0, { ...POLL, timeout: 45_000 }).catch(async (err: Error) => {
      const seen = await second.page.evaluate(() => ({ a: window.__cam.agents().filter((x) => x.id.startsWith('taxi')), c: window.__cam.convoys(), runs: window.__cam.scenarioRuns() }));
      throw new Error(`${err.message}\n${JSON.stringify(seen).slice(0, 3000)}\np0 ${JSON.stringify(p0)}`);
    });

    // The scripted SAR operation: activated by the embedded service (cam-services), with the scenario's units.
    await second.page.waitForFunction(() => window.__cam.operations().some((o) => o.id === 'sar-oracle-park' && o.status === 'active'), undefined, { ...POLL, timeout: 30_000 });
    const op = (await second.page.evaluate(() => window.__cam.operations().find((o) => o.id === 'sar-oracle-park')!))!;
    expect(op.issuedBy, 'the embedded SAR service handled it').toBe('cam-services');
    expect(op.units?.sort()).toEqual(['sar-1', 'sar-2', 'sar-3', 'sar-4']);
    const owners = await second.page.evaluate(() => [...new Set(window.__cam.agents().map((a) => a.ownerId))].sort());
    expect(owners, 'no second services process flies units of its own').toEqual(['cam-run-oracle-park-from-the-browser']);
    await expect(second.page.getByTestId('scenario-runs').locator('li[data-status=running]')).toHaveCount(runs.filter((r) => r.status === 'running').length);
  } catch (err) {
    throw new Error(`${(err as Error).message}\nhub output:\n${hub?.output.slice(-30).join('\n')}`);
  } finally {
    for (const c of contexts) await c.close().catch(() => undefined);
    await stopProcess(hub);
  }
});
