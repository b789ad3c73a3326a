import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { readHub, ratesSince } from '../metrics/hubRates';
import type { MessageTotals } from '../metrics/prometheus';
import { aligned, GROUPS, MetricsSeries, type SeriesGroup } from '../metrics/series';
import type { App } from '../app';
import { el } from './dom';

// The metrics panel: uPlot time series of each convoy's cohesion, polarisation and minimum
// separation, each SAR operation's coverage, and the hub's message rates (from /metrics). Live it
// samples the tab's own view of the world once a second into ring buffers; during a replay it
// plots the recording's figures up to the timeline's time. Charts follow the panel's size.

const TITLES: Record<SeriesGroup, string> = {
  cohesion: 'Cohesion (diameter, m)',
  polarisation: 'Polarisation',
  minSeparation: 'Min separation in convoy (m)',
  coverage: 'SAR coverage',
  hub: 'Hub messages / s',
};
const COLOURS = ['#f59e0b', '#38bdf8', '#a78bfa', '#34d399', '#f472b6', '#facc15', '#60a5fa', '#fb7185'];
const LIVE_SAMPLE_MS = 1000;
const METRICS_POLL_MS = 2000;
const REDRAW_MS = 500;
const LIVE_CAPACITY = 3600; // an hour at one sample a second

/** A recording's figures and the timeline's time (the replay player). */
export interface ReplaySeries {
  readonly metrics: MetricsSeries;
  readonly time: number;
}

interface Chart {
  group: SeriesGroup;
  names: string[];
  plot: uPlot | null;
  box: HTMLElement;
  data: (number | null)[][];
}

export class MetricsPanel {
  readonly root: HTMLElement;
  readonly live = new MetricsSeries(LIVE_CAPACITY);
  private replay: ReplaySeries | null = null;
  private readonly charts: Chart[];
  private readonly hubNote: HTMLElement;
  private readonly t0 = performance.now();
  private lastTotals: { at: number; totals: MessageTotals } | undefined;
  /** Why the hub's rates cannot be shown, or '' when they can. */
  hubStatus = 'not read yet';
  private drawnVersion = -1;
  private drawnUntil = -1;

  constructor(private readonly app: App, private readonly metricsUrl: string) {
    this.hubNote = el('p', { class: 'metrics-note' });
    const body = el('div', { class: 'metrics-body' });
    this.charts = GROUPS.map((group) => {
      const box = el('div', { class: 'metrics-chart', 'data-group': group }, el('h4', { text: TITLES[group] }));
      body.append(box);
      return { group, names: [], plot: null, box, data: [[]] };
    });
    body.append(this.hubNote);
    const details = el('details', { id: 'metrics-panel', open: '' }, el('summary', { text: 'Metrics' }), body);
    this.root = details;
    document.body.append(details);
    new ResizeObserver(() => this.resize()).observe(body);
    setInterval(() => this.sampleLive(), LIVE_SAMPLE_MS);
    setInterval(() => void this.pollHub(), METRICS_POLL_MS);
    setInterval(() => this.redraw(), REDRAW_MS);
    void this.pollHub();
  }

  /** Plots a recording's figures (null: back to live). */
  setReplay(player: ReplaySeries | null): void {
    this.replay = player;
    this.drawnVersion = -1;
    this.redraw();
  }

  private get source(): MetricsSeries {
    return this.replay?.metrics ?? this.live;
  }

  private sampleLive(): void {
    const t = (performance.now() - this.t0) / 1000;
    const states = new Map([...this.app.store.all()].map((r) => [r.id, r.state] as const));
    this.live.sample(t, states, this.app.world.convoys.values(), this.app.world.operations.values());
  }

  private async pollHub(): Promise<void> {
    if (this.replay) return;
    const reading = await readHub(this.metricsUrl);
    if (!reading.ok) {
      this.hubStatus = reading.reason;
      return;
    }
    const r = ratesSince(this.lastTotals, reading);
    if (r) {
      const t = (reading.at - this.t0) / 1000;
      this.live.push('hub', 'in', t, r.in);
      this.live.push('hub', 'out', t, r.out);
    }
    this.lastTotals = reading;
    this.hubStatus = '';
  }

  private redraw(): void {
    const source = this.source;
    const until = this.replay ? this.replay.time + 1e-9 : Infinity;
    if (source.version === this.drawnVersion && until === this.drawnUntil) return;
    this.drawnVersion = source.version;
    this.drawnUntil = until;
    this.hubNote.textContent = this.replay ? 'Replay: the recording\'s figures up to the timeline\'s time (hub rates are live only).' : this.hubStatus;
    for (const chart of this.charts) {
      const names = source.names(chart.group);
      chart.data = aligned(names.map((n) => source.get(chart.group, n)!), until);
      chart.box.hidden = names.length === 0;
      if (names.length === 0) continue;
      if (!chart.plot || names.join('\n') !== chart.names.join('\n')) {
        chart.plot?.destroy();
        chart.names = names;
        chart.plot = new uPlot(this.options(chart.group, names), chart.data as uPlot.AlignedData, chart.box);
      } else chart.plot.setData(chart.data as uPlot.AlignedData);
    }
    this.resize();
  }

  private options(group: SeriesGroup, names: string[]): uPlot.Options {
    const { width, height } = this.chartSize();
    return {
      width,
      height,
      legend: { show: true, live: false },
      cursor: { drag: { x: false, y: false } },
      scales: { x: { time: false }, ...(group === 'coverage' ? { y: { range: [0, 1] as uPlot.Range.MinMax } } : {}) },
      axes: [
        { stroke: '#cbd5e1', grid: { stroke: '#334155' }, size: 28, font: '10px sans-serif' },
        { stroke: '#cbd5e1', grid: { stroke: '#334155' }, size: 40, font: '10px sans-serif' },
      ],
      series: [{ label: 't (s)' }, ...names.map((n, i) => ({ label: n, stroke: COLOURS[i % COLOURS.length], width: 1.5, spanGaps: true }))],
    };
  }

  private chartSize(): { width: number; height: number } {
    const w = this.root.querySelector('.metrics-body')?.clientWidth ?? 320;
    return { width: Math.max(160, w - 8), height: 90 };
  }

  private resize(): void {
    const size = this.chartSize();
    for (const c of this.charts) if (c.plot && (c.plot.width !== size.width || c.plot.height !== size.height)) c.plot.setSize(size);
  }

  /** What is plotted now, per series key (`cohesion:convoy-1`...): [seconds, value] columns. */
  plotted(): { source: 'live' | 'replay'; hub: string; series: Record<string, [number[], number[]]> } {
    const series: Record<string, [number[], number[]]> = {};
    for (const c of this.charts) {
      if (!c.plot) continue;
      const xs = c.data[0] as number[];
      c.names.forEach((n, i) => {
        const col = c.data[i + 1] ?? [];
        const x: number[] = [];
        const y: number[] = [];
        for (let k = 0; k < xs.length; k++) if (col[k] !== null && col[k] !== undefined) (x.push(xs[k]), y.push(col[k] as number));
        series[`${c.group}:${n}`] = [x, y];
      });
    }
    return { source: this.replay ? 'replay' : 'live', hub: this.hubStatus, series };
  }

  /** Redraws at once (tests, after a seek). */
  refresh(): void {
    this.redraw();
  }
}
