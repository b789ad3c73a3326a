import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { beforeAll, describe, expect, it } from 'vitest';
import type { Plot } from '../src/report-html/html';
import type { Report } from '../src/runner/report';

// `cam run … --html`: a page that needs no network, whose plots carry the report's series and the run's own
// (minimum separation per convoy, SAR coverage), drawn by uPlot in a real browser.

const root = fileURLToPath(new URL('../../../', import.meta.url));
const bin = fileURLToPath(new URL('../bin/cam.mjs', import.meta.url));
const dir = mkdtempSync(join(tmpdir(), 'cam-html-'));
const html = join(dir, 'report.html');
const json = join(dir, 'report.json');
let page: string;
let report: Report;
let plots: Plot[];

beforeAll(() => {
  const demo = JSON.parse(readFileSync(join(root, 'scenarios/oracle-park-sar.json'), 'utf8')) as Record<string, unknown>;
  const scenario = join(dir, 'demo-120s.json');
  writeFileSync(scenario, JSON.stringify({ ...demo, duration: 120 }));
  const r = spawnSync(process.execPath, [bin, 'run', scenario, '--quiet', '--html', html, '--record', join(dir, 'run.mcap'), '--out', json], { cwd: root, encoding: 'utf8', timeout: 120_000 });
  expect(r.status, r.stderr).toBe(0);
  page = readFileSync(html, 'utf8');
  report = JSON.parse(readFileSync(json, 'utf8')) as Report;
  const data = /<script type="application\/json" id="cam-plots">(.*?)<\/script>/s.exec(page)![1];
  plots = JSON.parse(data) as Plot[];
}, 150_000);

describe('cam run --html', () => {
  it('is self-contained: no external script, style, image or font', () => {
    expect(page).not.toMatch(/<script[^>]+src=/i);
    expect(page).not.toMatch(/<link\b/i);
    expect(page).not.toMatch(/(src|href)\s*=\s*["']?(https?:)?\/\//i);
    expect(page).not.toMatch(/url\(\s*["']?(https?:)?\/\//i);
    expect(page).not.toMatch(/@import/);
    expect(page).toContain('uPlot'); // inlined
  });

  it("plots the report's convoy series and the run's minimum separation and coverage", () => {
    expect(plots.map((p) => p.id)).toEqual(['cohesion', 'polarisation', 'min-separation', 'coverage']);
    const byId = Object.fromEntries(plots.map((p) => [p.id, p]));
    expect(byId.cohesion.series).toEqual([{ label: 'convoy-1', points: report.convoys[0].cohesion!.series }]);
    expect(byId.polarisation.series).toEqual([{ label: 'convoy-1', points: report.convoys[0].polarisation!.series }]);
    // Minimum separation at every sample (10 Hz for 120 s), never below the report's minimum for the convoy while it flew.
    const sep = byId['min-separation'].series[0];
    expect(sep.label).toBe('convoy-1');
    expect(sep.points).toHaveLength(10 * 120);
    expect(Math.min(...sep.points.map((p) => p[1]))).toBeCloseTo(report.convoys[0].minSeparation!.value, 0);
    // Coverage as the SAR service reported it: rising to the report's figure.
    const cov = byId.coverage.series[0];
    expect(cov.label).toBe('sar-oracle-park');
    for (let i = 1; i < cov.points.length; i++) expect(cov.points[i][1]).toBeGreaterThanOrEqual(cov.points[i - 1][1]);
    expect(cov.points.at(-1)![1]).toBeCloseTo(report.sar[0].coverage, 3);
    // The tables.
    expect(page).toContain('<h2>Convoys</h2>');
    expect(page).toContain('sar-oracle-park');
  });

  it('draws four uPlot charts in Chromium, offline', () => {
    const chromium = '/usr/bin/chromium';
    if (!existsSync(chromium)) throw new Error('no Chromium: run scripts/ensure-deps.sh');
    const r = spawnSync(chromium, ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--window-size=1200,1600', '--virtual-time-budget=5000', '--dump-dom', `file://${html}`], { encoding: 'utf8', timeout: 60_000 });
    expect(r.status, r.stderr).toBe(0);
    expect(r.stdout.match(/class="uplot/g)?.length).toBe(4);
    expect(r.stdout.match(/<canvas/g)?.length).toBe(4);
  }, 90_000);
});
