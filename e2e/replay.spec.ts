import { mkdtemp, readFile, rm } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { expect, test } from '@playwright/test';
import { distance, openTab, POLL, waitForAgents } from './helpers';
import { positionAt, readPositions, recordHeadless, type RecordedPositions } from './recording';

// The Oracle Park demo recorded headless (`cam run --record`), opened in the web app through its
// file picker: the tab stops publishing, seeking puts every agent where the recording has it at
// that time, the scene draws them with the SAR area and the convoy route, play advances the
// timeline, and the metrics panel plots the report's convoy and SAR series. Closing returns to live.

interface Summary { series: [number, number][]; min: number; max: number }
interface Report {
  convoys: { id: string; cohesion: Summary; polarisation: Summary; minSeparation: { value: number; t: number } }[];
  sar: { id: string; coverage: number; units: string[] }[];
}

let dir = '';
let mcap = '';
let report: Report;
let recorded: RecordedPositions;

test.beforeAll(async () => {
  dir = await mkdtemp(join(tmpdir(), 'cam-replay-'));
  mcap = join(dir, 'oracle-park.mcap');
  const reportFile = join(dir, 'report.json');
  await recordHeadless('scenarios/oracle-park-sar.json', mcap, reportFile, 90_000);
  report = JSON.parse(await readFile(reportFile, 'utf8')) as Report;
  recorded = await readPositions(mcap);
});

test.afterAll(async () => {
  if (dir) await rm(dir, { recursive: true, force: true });
});

test('a recording opened in the tab: seek, play, the scene and the metrics follow the timeline', async ({ browser }, testInfo) => {
  test.setTimeout(180_000);
  const { page, context } = await openTab(browser);
  await page.setInputFiles('#replay-file', mcap);
  await page.waitForFunction(() => window.__cam.replay.isOpen(), undefined, { ...POLL, timeout: 30_000 });
  // A viewer of the file: the hub link is closed, so nothing is published.
  expect(await page.evaluate(() => window.__cam.status())).toBe('disconnected');
  expect(await page.evaluate(() => window.__cam.replay.duration())).toBeCloseTo(360, 0);
  expect(await page.evaluate(() => window.__cam.replay.start())).toBe(Number(recorded.startNs) / 1e9);

  // Between two recorded states (they are 0.1 s apart), so interpolation is exercised.
  const t = 95.25;
  await page.evaluate((at) => window.__cam.replay.seek(at), t);
  expect(await page.evaluate(() => window.__cam.replay.time())).toBe(t);
  const shown = await page.evaluate(() => window.__cam.replay.agents());
  const expected = [...recorded.agents].map(([id, track]) => [id, positionAt(track, t)] as const).filter(([, p]) => p !== undefined);
  expect(shown.map((a) => a.id).sort()).toEqual(expected.map(([id]) => id).sort());
  for (const [id, p] of expected) {
    const a = shown.find((s) => s.id === id)!;
    // Linear interpolation of positions on both sides: equal but for floating point.
    expect(distance(a.position, p!), id).toBeLessThan(1e-6);
  }
  // The scene draws the recording, not the live world: every agent, the SAR area, the convoy route.
  await page.waitForFunction((n) => window.__cam.stats().agentsDrawn === n, expected.length, { ...POLL, timeout: 15_000 });
  const drawn = await page.evaluate(() => window.__cam.drawn());
  expect(drawn.operations).toContain(report.sar[0].id);
  expect(drawn.convoys.map((c) => c.id)).toContain(report.convoys[0].id);
  // The SAR operation is active at that time (activated at 30 s): each unit's search track is drawn.
  await page.waitForFunction((n) => window.__cam.replay.searchTracks() === n, report.sar[0].units.length, { ...POLL, timeout: 15_000 });

  // Play at 8x: the clock moves on and agents with it.
  await page.evaluate(() => {
    window.__cam.replay.speed(8);
    window.__cam.replay.play();
  });
  await page.waitForFunction((from) => window.__cam.replay.time() > from + 2, t, { ...POLL, timeout: 30_000 });
  await page.evaluate(() => window.__cam.replay.pause());
  const later = await page.evaluate(() => window.__cam.replay.time());
  const moved = await page.evaluate(() => window.__cam.replay.agents());
  const leader = report.convoys[0] && moved.find((a) => a.id === 'taxi-1');
  if (leader) expect(distance(leader.position, positionAt(recorded.agents.get('taxi-1')!, later)!)).toBeLessThan(1e-6);

  // The metrics panel at the end of the recording plots the report's series. The report keeps the
  // worst value of each of 60 equal buckets of its 10 Hz samples (max for cohesion, min for
  // polarisation), rounded to 3 decimals; the panel samples the same 10 Hz grid from the recorded
  // states (the states the runner sampled), so each bucket's worst plotted point equals the
  // report's within that rounding (tolerance 1e-3).
  await page.evaluate(() => window.__cam.replay.seek(window.__cam.replay.duration()));
  const plotted = await page.evaluate(() => window.__cam.metrics());
  expect(plotted.source).toBe('replay');
  for (const c of report.convoys) {
    const check = (key: string, summary: Summary, worst: (a: number, b: number) => number) => {
      const [xs, ys] = plotted.series[`${key}:${c.id}`];
      expect(xs.length, key).toBeGreaterThan(summary.series.length);
      let from = -Infinity;
      for (const [tb, vb] of summary.series) {
        let v: number | undefined;
        for (let i = 0; i < xs.length; i++) if (xs[i] > from + 1e-6 && xs[i] <= tb + 1e-6) v = v === undefined ? ys[i] : worst(v, ys[i]);
        expect(v, `${key} ${c.id} bucket ending ${tb}`).toBeDefined();
        expect(Math.abs(v! - vb), `${key} ${c.id} bucket ending ${tb}`).toBeLessThanOrEqual(1e-3);
        from = tb;
      }
      expect(Math.abs(ys.reduce((a, b) => worst(a, b)) - (worst === Math.max ? summary.max : summary.min))).toBeLessThanOrEqual(1e-3);
    };
    check('cohesion', c.cohesion, Math.max);
    check('polarisation', c.polarisation, Math.min);
    const [sx, sy] = plotted.series[`minSeparation:${c.id}`];
    const k = sy.indexOf(Math.min(...sy));
    expect(Math.abs(sy[k] - c.minSeparation.value)).toBeLessThanOrEqual(1e-3);
    expect(Math.abs(sx[k] - c.minSeparation.t)).toBeLessThanOrEqual(0.01);
  }
  const coverage = Object.entries(plotted.series).filter(([key]) => key.startsWith('coverage:'));
  expect(coverage).toHaveLength(report.sar.length);
  for (const [, [, ys]] of coverage) expect(ys[ys.length - 1]).toBeCloseTo(report.sar[0].coverage, 3);
  // Seeking back trims the plots to the timeline's time.
  await page.evaluate(() => window.__cam.replay.seek(60));
  const trimmed = await page.evaluate(() => window.__cam.metrics());
  expect(Math.max(...trimmed.series[`cohesion:${report.convoys[0].id}`][0])).toBeLessThanOrEqual(60);

  await page.evaluate(() => window.__cam.replay.seek(120));
  await page.evaluate(() => window.__cam.metrics()); // redraws the plots up to the new time
  const frames = await page.evaluate(() => window.__cam.stats().frames);
  await page.waitForFunction((n) => window.__cam.stats().frames > n + 1, frames, { ...POLL, timeout: 20_000 });
  const shot = testInfo.outputPath('replay.png');
  await page.screenshot({ path: shot });
  await testInfo.attach('replay', { path: shot, contentType: 'image/png' });

  // Closing the recording goes back to the live world.
  await page.click('#replay-close');
  await page.waitForFunction(() => !window.__cam.replay.isOpen() && window.__cam.connected(), undefined, { ...POLL, timeout: 30_000 });
  expect((await page.evaluate(() => window.__cam.metrics())).source).toBe('live');
  await context.close();
});

test('a recording dropped on the page opens too; live, the panel plots the hub\'s message rates from /metrics', async ({ browser }) => {
  const { page, context } = await openTab(browser);
  // Live: one spawned agent publishes 10 states a second, so the hub's counters move.
  const id = await page.evaluate(() => window.__cam.spawn({ type: 'quadrotor' }));
  await waitForAgents(page, [id], 15_000);
  await page.waitForFunction(() => {
    const m = window.__cam.metrics();
    const [, ins] = m.series['hub:in'] ?? [[], []];
    return m.source === 'live' && m.hub === '' && ins.length >= 2 && ins[ins.length - 1] > 0;
  }, undefined, { ...POLL, timeout: 30_000 });

  // Drag and drop: a File in a DataTransfer, dropped on the page.
  const bytes = (await readFile(mcap)).toString('base64');
  const transfer = await page.evaluateHandle((b64) => {
    const raw = atob(b64);
    const data = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) data[i] = raw.charCodeAt(i);
    const dt = new DataTransfer();
    dt.items.add(new File([data], 'oracle-park.mcap'));
    return dt;
  }, bytes);
  await page.dispatchEvent('body', 'drop', { dataTransfer: transfer });
  await page.waitForFunction(() => window.__cam.replay.isOpen(), undefined, { ...POLL, timeout: 30_000 });
  expect(await page.evaluate(() => window.__cam.status())).toBe('disconnected');
  await page.evaluate(() => window.__cam.replay.seek(30));
  const shown = await page.evaluate(() => window.__cam.replay.agents());
  expect(shown.length).toBe([...recorded.agents.values()].filter((a) => a.t[0] <= 30).length);
  await page.evaluate(() => window.__cam.replay.close());
  await page.waitForFunction(() => window.__cam.connected(), undefined, { ...POLL, timeout: 30_000 });
  await context.close();
});
