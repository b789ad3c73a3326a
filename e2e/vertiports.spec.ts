import { execFileSync, spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { expect, test } from '@playwright/test';
import { hubUrl, openTab, POLL } from './helpers';

// Vertiports in the browser: the vertiport service runs as its own process (`cam vertiports`) against the
// hub under test. A tab draws the three default vertiports as 3-D pads; the operator announces a fourth
// from the panel and the service takes it on; slot requests put vehicles in a vertiport's queue and turn
// its pads from free to reserved and occupied, and the drawn pads and queue boxes follow; a cancelled
// request leaves the queue.

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const CAM = 'packages/services/bin/cam.mjs';

let service: ChildProcess | undefined;
let output = '';

test.beforeAll(async () => {
  const token = execFileSync(process.execPath, [CAM, 'token', '--role', 'service', '--sub', 'e2e-vertiports', '--ttl', '1h'], { cwd: ROOT }).toString().trim();
  service = spawn(process.execPath, [CAM, 'vertiports', '--hub', hubUrl(), '--id', 'e2e-vertiports'], { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, CAM_TOKEN: token } });
  const child = service;
  await new Promise<void>((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`cam vertiports not ready within 45 s:\n${output}`)), 45_000);
    child.stderr!.on('data', (d: Buffer) => {
      output += d.toString();
      if (/cam vertiports: ready on/.test(output)) {
        clearTimeout(timer);
        resolve();
      }
    });
    child.once('exit', (code) => reject(new Error(`cam vertiports exited (${code}):\n${output}`)));
  });
});

test.afterAll(async () => {
  if (!service || service.exitCode !== null) return;
  const exited = new Promise<void>((resolve) => service!.once('exit', () => resolve()));
  service.kill('SIGTERM');
  await exited;
});

test('pads and queues are drawn and follow the slots', async ({ browser }) => {
  const tab = await openTab(browser);
  const page = tab.page;
  // The service republishes every 2 s: the three default vertiports are drawn soon after the tab joins.
  await page.waitForFunction(() => {
    const drawn = window.__camVertiports?.drawn() ?? [];
    return ['vp-oracle-park', 'vp-ferry-building', 'vp-mission-bay'].every((id) => drawn.some((d) => d.id === id));
  }, undefined, { ...POLL, timeout: 20_000 });
  const drawn = await page.evaluate(() => window.__camVertiports!.drawn());
  expect(drawn.find((d) => d.id === 'vp-oracle-park')!.pads).toHaveLength(3);
  expect(drawn.find((d) => d.id === 'vp-ferry-building')!.pads).toHaveLength(2);
  await expect(page.getByTestId('vertiport-vp-mission-bay')).toContainText('Mission Bay');
  await page.screenshot({ path: test.info().outputPath('vertiports.png') });

  // Spawn from the panel: the service takes the new vertiport on and publishes it as its own.
  await page.fill('input[name=vp-name]', 'Pier 39');
  await page.fill('input[name=vp-pads]', '2');
  await page.getByTestId('vertiport-add').click();
  await page.waitForFunction(() => window.__camVertiports!.list().some((v) => v.id === 'vp-pier-39' && v.issuedBy === 'e2e-vertiports' && v.pads.length === 2), undefined, { ...POLL, timeout: 15_000 });
  await page.waitForFunction(() => window.__camVertiports!.drawn().some((d) => d.id === 'vp-pier-39' && d.pads.length === 2), undefined, POLL);

  // Three landings requested at the two-pad vertiport: two pads taken at once, the third waits in the queue.
  const now = await page.evaluate(() => Date.now());
  for (const i of [1, 2, 3]) {
    await page.evaluate(([i, eta]) => window.__camVertiports!.request({ requestId: `e2e-r${i}`, agentId: `e2e-taxi-${i}`, vertiportId: 'vp-pier-39', operation: 'landing', eta }), [i, now + 1_500] as const);
  }
  await page.waitForFunction(() => {
    const d = window.__camVertiports!.drawn().find((x) => x.id === 'vp-pier-39');
    return d?.queueBoxes === 3 && d.pads.every((p) => p.status === 'occupied');
  }, undefined, { ...POLL, timeout: 15_000 });
  const busy = await page.evaluate(() => window.__camVertiports!.drawn().find((x) => x.id === 'vp-pier-39')!);
  // Occupied pads are drawn red (the colour changed from the free green).
  expect(busy.pads.map((p) => p.colour)).toEqual([0xd6402b, 0xd6402b]);
  const slots = await page.evaluate(() => window.__camVertiports!.slots().filter((s) => s.vertiportId === 'vp-pier-39' && s.status === 'assigned'));
  expect(slots).toHaveLength(3);
  const third = slots.sort((a, b) => a.start! - b.start!)[2];
  expect(third.start! - slots[0].start!).toBeGreaterThanOrEqual(90_000 - 1);
  await expect(page.getByTestId('vertiport-vp-pier-39').getByTestId('queue')).toHaveText(/queue 3/);

  // The third withdraws: it leaves the queue, drawn and listed.
  await page.evaluate((r) => window.__camVertiports!.request({ ...r, cancel: true }), { requestId: third.requestId, agentId: third.agentId, vertiportId: 'vp-pier-39', operation: 'landing' as const, eta: third.eta });
  await page.waitForFunction(() => window.__camVertiports!.drawn().find((x) => x.id === 'vp-pier-39')?.queueBoxes === 2, undefined, { ...POLL, timeout: 10_000 });
  await expect(page.getByTestId('vertiport-vp-pier-39').getByTestId('queue')).toHaveText(/queue 2/);
  await page.screenshot({ path: test.info().outputPath('vertiports-busy.png') });
  await tab.context.close();
});
