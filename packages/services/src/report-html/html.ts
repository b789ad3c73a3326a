import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import type { Report } from '../runner/report';
import type { Series } from './collect';

// `cam run … --html report.html`: one self-contained page (uPlot and the data inlined, nothing fetched) with the
// run's plots (per convoy cohesion radius, polarisation and minimum separation; per SAR operation coverage) and
// the report's summary tables.

const require = createRequire(import.meta.url);
const UPLOT_JS = () => readFileSync(require.resolve('uplot/dist/uPlot.iife.min.js'), 'utf8');
const UPLOT_CSS = () => readFileSync(require.resolve('uplot/dist/uPlot.min.css'), 'utf8');

export interface Plot {
  id: string;
  title: string;
  unit: string;
  series: Series[];
}

const esc = (s: unknown): string => String(s ?? '').replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
const num = (x: unknown, d = 2): string => (typeof x === 'number' ? String(Math.round(x * 10 ** d) / 10 ** d) : x === null || x === undefined ? '–' : esc(x));
/** JSON safe inside a <script> element. */
const scriptJson = (x: unknown): string => JSON.stringify(x).replace(/</g, '\\u003c');

function table(heads: string[], rows: string[][]): string {
  if (rows.length === 0) return '<p class="none">none</p>';
  return `<table><thead><tr>${heads.map((h) => `<th>${esc(h)}</th>`).join('')}</tr></thead><tbody>${rows
    .map((r) => `<tr>${r.map((c) => `<td>${c}</td>`).join('')}</tr>`)
    .join('')}</tbody></table>`;
}

/** The plots of a report and the collector's series, in the order the page shows them. */
export function reportPlots(report: Report, extra: { minSeparation: Series[]; coverage: Series[] }): Plot[] {
  const fromReport = (pick: (c: Report['convoys'][number]) => { series: [number, number][] } | null | undefined): Series[] =>
    report.convoys.flatMap((c) => {
      const s = pick(c)?.series;
      return s ? [{ label: c.id, points: s }] : [];
    });
  return [
    { id: 'cohesion', title: 'Convoy cohesion radius (largest distance between two members)', unit: 'm', series: fromReport((c) => c.cohesion) },
    { id: 'polarisation', title: 'Convoy polarisation (|mean unit velocity|, 1 = aligned)', unit: '', series: fromReport((c) => c.polarisation) },
    { id: 'min-separation', title: 'Minimum separation inside each convoy', unit: 'm', series: extra.minSeparation },
    { id: 'coverage', title: 'SAR coverage (fraction of the area searched)', unit: '', series: extra.coverage },
  ];
}

export function renderHtml(report: Report, plots: Plot[]): string {
  const convoys = table(
    ['convoy', 'status', 'members', 'cohesion mean / max (m)', 'polarisation mean / min', 'min separation (m)', 'separation ok', 'arrived at (s)', 'delay (s)', 'extra distance (m)', 'revisions'],
    report.convoys.map((c) => [
      esc(c.id), esc(c.status), String(c.members.length),
      `${num(c.cohesion?.mean, 1)} / ${num(c.cohesion?.max, 1)}`, `${num(c.polarisation?.mean, 3)} / ${num(c.polarisation?.min, 3)}`,
      num(c.minSeparation?.value, 1), c.separationOk === null ? '–' : c.separationOk ? 'yes' : '<b>no</b>',
      num(c.route.arrivedAt), num(c.route.delay), num(c.route.extraDistance, 1), String(c.route.revisions),
    ]),
  );
  const sar = table(
    ['operation', 'units', 'pattern', 'track spacing (m)', 'active from (s)', 'ended at (s)', 'end reason', 'coverage', 'time to end (s)'],
    report.sar.map((o) => [esc(o.id), String(o.units.length), esc(o.pattern), num(o.trackSpacing, 1), num(o.activatedAt), num(o.endedAt), esc(o.endReason ?? '–'), `${num(o.coverage * 100, 1)}%`, num(o.coverageTime)]),
  );
  const zones = table(
    ['zone', 'active from (s)', 'active to (s)', 'exempt', 'intrusions', 'seconds inside', 'min clearance (m)', 'closest agent'],
    report.zones.map((z) => [esc(z.id), num(z.activeFrom), num(z.activeTo), String(z.exempt.length), String(z.intrusions), num(z.intrusionSeconds), num(z.minClearance, 1), esc(z.closestAgent)]),
  );
  const sep = report.separation;
  const separation = table(
    ['threshold (m)', 'closest approach (m)', 'between', 'at (s)', 'samples below threshold', 'samples'],
    [[num(sep.threshold), num(sep.min?.value, 2), esc(sep.min?.between?.join(' – ')), num(sep.min?.t), String(sep.lossSamples), String(sep.samples)]],
  );
  const warnings = report.warnings.length ? `<h2>Warnings</h2><ul>${report.warnings.map((w) => `<li>${esc(w)}</li>`).join('')}</ul>` : '';
  return `<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>${esc(report.scenario)}: run report</title>
<style>${UPLOT_CSS()}
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5rem auto; max-width: 1200px; padding: 0 1rem; color: #1d232a; }
h1 { font-size: 1.5rem; margin-bottom: .2rem; } h2 { font-size: 1.15rem; margin-top: 2rem; }
.facts { color: #555; } .none { color: #777; }
table { border-collapse: collapse; width: 100%; font-variant-numeric: tabular-nums; }
th, td { border-bottom: 1px solid #dde; padding: .3rem .5rem; text-align: right; } th:first-child, td:first-child { text-align: left; }
th { background: #f3f5f8; font-weight: 600; }
.plots { display: grid; grid-template-columns: repeat(auto-fit, minmax(480px, 1fr)); gap: 1rem; }
.plot { min-width: 0; } .plot h3 { font-size: .95rem; margin: .5rem 0; }
</style></head><body>
<h1>${esc(report.scenario)}</h1>
<p class="facts">seed ${esc(report.seed)} · ${num(report.simulated, 1)} s simulated (dt ${esc(report.dt)} s) · ${esc(report.agents)} agents</p>
<h2>Plots</h2>
<div class="plots">${plots.map((p) => `<div class="plot"><h3>${esc(p.title)}</h3><div id="plot-${esc(p.id)}" data-plot="${esc(p.id)}"></div></div>`).join('')}</div>
<h2>Convoys</h2>${convoys}
<h2>Separation (all agents)</h2>${separation}
<h2>No-fly zones</h2>${zones}
<p>Intrusions by non-exempt agents: ${esc(report.intrusions.count)}, ${num(report.intrusions.seconds)} s inside.</p>
<h2>Search and rescue</h2>${sar}
${warnings}
<script>${UPLOT_JS()}</script>
<script type="application/json" id="cam-plots">${scriptJson(plots)}</script>
<script type="application/json" id="cam-report">${scriptJson(report)}</script>
<script>
(function () {
  var plots = JSON.parse(document.getElementById('cam-plots').textContent);
  var colours = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
  window.__camReport = { plots: plots, charts: {} };
  plots.forEach(function (p) {
    var el = document.getElementById('plot-' + p.id);
    if (p.series.length === 0) { el.textContent = 'no data'; return; }
    // One x axis (simulation seconds) for every series of a plot: uPlot.join aligns them, gaps stay gaps.
    var data = uPlot.join(p.series.map(function (s) {
      return [s.points.map(function (q) { return q[0]; }), s.points.map(function (q) { return q[1]; })];
    }));
    var opts = {
      width: el.clientWidth || 560, height: 260,
      scales: { x: { time: false } },
      axes: [{ label: 'simulation time (s)' }, { label: p.unit }],
      series: [{ label: 't (s)' }].concat(p.series.map(function (s, i) {
        return { label: s.label, stroke: colours[i % colours.length], width: 1.5, spanGaps: true };
      })),
    };
    var chart = new uPlot(opts, data, el);
    window.__camReport.charts[p.id] = chart;
    new ResizeObserver(function () { chart.setSize({ width: el.clientWidth, height: 260 }); }).observe(el);
  });
})();
</script>
</body></html>
`;
}
