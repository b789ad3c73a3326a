import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { makeGrid, parseSeeds, parseSet } from '../src/sweep/grid';
import { stat, t975 } from '../src/sweep/stats';
import type { SweepSummary } from '../src/sweep/sweep';

// `cam sweep` as its own process: 2 buffer values x 3 seeds of the Oracle Park demo (first 60 s, with seeded
// variation), in two child processes; the files it writes, and that a second run writes the same ones.

const root = fileURLToPath(new URL('../../../', import.meta.url));
const bin = fileURLToPath(new URL('../bin/cam.mjs', import.meta.url));
const dir = mkdtempSync(join(tmpdir(), 'cam-sweep-'));

function cam(args: string[]): Promise<{ code: number | null; out: string; err: string }> {
  return new Promise((resolve) => {
    const child = spawn(process.execPath, [bin, ...args], { cwd: root, stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    child.stdout.on('data', (d: Buffer) => (out += d.toString()));
    child.stderr.on('data', (d: Buffer) => (err += d.toString()));
    child.once('exit', (code) => resolve({ code, out, err }));
  });
}

function parseCsv(text: string): Record<string, string>[] {
  const [head, ...lines] = text.trimEnd().split('\n');
  const names = head.split(',');
  return lines.map((l) => Object.fromEntries(l.split(',').map((v, i) => [names[i], v])));
}

describe('cam sweep', () => {
  const scenario = join(dir, 'demo-60s.json');
  const demo = JSON.parse(readFileSync(join(root, 'scenarios/oracle-park-sar.json'), 'utf8')) as Record<string, unknown>;
  writeFileSync(scenario, JSON.stringify({ ...demo, duration: 60, variation: { position: 20, eventTime: 5 } }));

  it('2 values x 3 seeds: 6 rows, summary means equal the rows\' means, seeds change the runs, a second sweep writes the same files', async () => {
    const args = (out: string) => ['sweep', scenario, '--seeds', '1..3', '--set', 'services.convoy.buffer=150,300', '--jobs', '2', '--out', out];
    const a = await cam(args(join(dir, 'a')));
    expect(a.code, a.err).toBe(0);
    const b = await cam([...args(join(dir, 'b')), '--jobs', '1']);
    expect(b.code, b.err).toBe(0);
    const csv = readFileSync(join(dir, 'a', 'runs.csv'), 'utf8');
    expect(readFileSync(join(dir, 'b', 'runs.csv'), 'utf8')).toBe(csv);
    expect(readFileSync(join(dir, 'b', 'summary.json'), 'utf8')).toBe(readFileSync(join(dir, 'a', 'summary.json'), 'utf8'));

    const rows = parseCsv(csv);
    expect(rows).toHaveLength(6);
    expect(rows.map((r) => [r.run, r.seed, r['services.convoy.buffer']])).toEqual([
      ['1', '1', '150'], ['2', '2', '150'], ['3', '3', '150'], ['4', '1', '300'], ['5', '2', '300'], ['6', '3', '300'],
    ]);
    const metric = 'convoys.convoy-1.cohesion.mean';
    expect(Object.keys(rows[0])).toEqual(expect.arrayContaining([metric, 'separation.min.value', 'sar.sar-oracle-park.coverage']));
    // The seed changes the run (variation scatters start points and event times).
    expect(new Set(rows.slice(0, 3).map((r) => r[metric])).size).toBe(3);

    const summary = JSON.parse(readFileSync(join(dir, 'a', 'summary.json'), 'utf8')) as SweepSummary;
    expect(summary.runs).toBe(6);
    expect(summary.groups.map((g) => g.params)).toEqual([{ 'services.convoy.buffer': 150 }, { 'services.convoy.buffer': 300 }]);
    for (const g of summary.groups) {
      const mine = rows.filter((r) => Number(r['services.convoy.buffer']) === g.params['services.convoy.buffer']);
      expect(g.runs).toBe(3);
      for (const [name, s] of Object.entries(g.metrics)) {
        const values = mine.map((r) => Number(r[name]));
        const mean = values.reduce((x, y) => x + y, 0) / values.length;
        expect(s.mean, name).toBeCloseTo(mean, 9);
        expect(s.n).toBe(3);
        expect(s.ci95[0]).toBeLessThanOrEqual(s.mean);
        expect(s.ci95[1]).toBeGreaterThanOrEqual(s.mean);
      }
    }
    // The table on stdout: a column per value, the metric rows.
    expect(a.out).toMatch(/buffer=150\s+buffer=300/);
    expect(a.out).toContain(metric);
  }, 240_000);

  it('refuses bad input by name before running anything', async () => {
    const typo = await cam(['sweep', scenario, '--seeds', '1..2', '--set', 'services.convoy.bufer=1,2', '--out', join(dir, 'x')]);
    expect(typo.code).toBe(1);
    expect(typo.err).toMatch(/services\.convoy.*bufer/);
    const range = await cam(['sweep', scenario, '--set', 'services.convoy.buffer=-5', '--out', join(dir, 'x')]);
    expect(range.code).toBe(1);
    expect(range.err).toContain('services.convoy.buffer');
    const noOut = await cam(['sweep', scenario, '--seeds', '1..2']);
    expect(noOut.code).toBe(1);
    expect(noOut.err).toContain('missing --out DIR');
  }, 60_000);

  it('grid, seeds and statistics', () => {
    expect(parseSeeds('1..3,7,10..11')).toEqual([1, 2, 3, 7, 10, 11]);
    expect(() => parseSeeds('5..1')).toThrow("--seeds: '5..1' runs backwards");
    expect(() => parseSeeds('1,x')).toThrow("--seeds: 'x' is not a seed or a range");
    expect(() => parseSeeds('1..3,2')).toThrow('--seeds: seed 2 is given twice');
    expect(parseSet('services.convoy.buffer=100,200.5')).toEqual({ path: 'services.convoy.buffer', values: [100, 200.5] });
    expect(parseSet('services.convoy.returnToNominal=true,false').values).toEqual([true, false]);
    expect(() => parseSet('buffer')).toThrow('--set: \'buffer\' is not PATH=VALUE');
    expect(() => parseSet('a.b=1,,2')).toThrow('--set a.b: an empty value');
    const grid = makeGrid([1, 2], [parseSet('a=1,2'), parseSet('b=x,y')]);
    expect(grid.map((r) => [r.seed, r.params.a, r.params.b])).toEqual([
      [1, 1, 'x'], [2, 1, 'x'], [1, 1, 'y'], [2, 1, 'y'], [1, 2, 'x'], [2, 2, 'x'], [1, 2, 'y'], [2, 2, 'y'],
    ]);
    const s = stat([1, 2, 3, 4]);
    expect(s.mean).toBe(2.5);
    expect(s.sd).toBeCloseTo(Math.sqrt(5 / 3), 12);
    expect(s.ci95[1] - s.mean).toBeCloseTo((3.182 * Math.sqrt(5 / 3)) / 2, 9);
    expect(stat([7]).ci95).toEqual([7, 7]);
    expect(t975(1000)).toBeGreaterThan(1.96);
    expect(t975(1000)).toBeLessThan(1.98);
  });
});
