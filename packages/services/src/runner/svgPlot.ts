// A small SVG line-plot writer for study figures: several series over one x axis, each point a
// value with an optional [low, high] whisker (e.g. the range over seeds), linear axes with rounded
// ticks, a legend, optional horizontal reference lines. No dependencies; the same input gives the
// same bytes, so figures can be committed and compared.

export interface PlotPoint {
  x: number;
  y: number;
  low?: number;
  high?: number;
}

export interface PlotSeries {
  label: string;
  points: PlotPoint[];
  /** Stroke colour (CSS); default from a fixed palette by index. */
  color?: string;
  dashed?: boolean;
}

export interface PlotSpec {
  title: string;
  xLabel: string;
  yLabel: string;
  series: PlotSeries[];
  /** Horizontal lines, e.g. a threshold. */
  references?: { y: number; label: string }[];
  width?: number;
  height?: number;
  /** Room on the right for the legend, px (default 180). */
  legendWidth?: number;
  /** Force the y range (default: the data and references, padded). */
  yMin?: number;
  yMax?: number;
}

const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2'];

const esc = (s: string): string => s.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;').replace(/"/g, '&quot;');
const num = (v: number): string => (Math.round(v * 100) / 100).toString();

/** Tick values covering [lo, hi] at a 1, 2 or 5 x 10^k step, about `count` of them. */
export function niceTicks(lo: number, hi: number, count = 5): number[] {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) ?? 10 * mag;
  const ticks: number[] = [];
  for (let t = Math.ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step) ticks.push(Math.round(t / step) * step + 0); // + 0 turns -0 into 0
  return ticks;
}

const label = (v: number): string => {
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(1);
  return String(Math.round(v * 1000) / 1000);
};

/** The plot as an SVG document. Throws when a series has no finite point. */
export function linePlot(spec: PlotSpec): string {
  const W = spec.width ?? 640;
  const H = spec.height ?? 400;
  const m = { left: 64, right: spec.legendWidth ?? 180, top: 36, bottom: 48 };
  const pw = W - m.left - m.right;
  const ph = H - m.top - m.bottom;
  const xs: number[] = [];
  const ys: number[] = [];
  for (const s of spec.series) {
    const finite = s.points.filter((p) => Number.isFinite(p.x) && Number.isFinite(p.y));
    if (finite.length === 0) throw new Error(`linePlot: series '${s.label}' has no finite point`);
    for (const p of finite) {
      xs.push(p.x);
      ys.push(p.y, p.low ?? p.y, p.high ?? p.y);
    }
  }
  for (const r of spec.references ?? []) ys.push(r.y);
  let x0 = Math.min(...xs);
  let x1 = Math.max(...xs);
  if (x1 === x0) [x0, x1] = [x0 - 1, x1 + 1];
  let y0 = spec.yMin ?? Math.min(...ys.filter(Number.isFinite));
  let y1 = spec.yMax ?? Math.max(...ys.filter(Number.isFinite));
  if (y1 === y0) [y0, y1] = [y0 - 1, y1 + 1];
  const pad = 0.05 * (y1 - y0);
  if (spec.yMin === undefined) y0 -= pad;
  if (spec.yMax === undefined) y1 += pad;
  const sx = (x: number) => m.left + ((x - x0) / (x1 - x0)) * pw;
  const sy = (y: number) => m.top + ph - ((Math.min(Math.max(y, y0), y1) - y0) / (y1 - y0)) * ph;

  const out: string[] = [];
  out.push(`<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H}" viewBox="0 0 ${W} ${H}" font-family="sans-serif" font-size="12">`);
  out.push(`<rect width="${W}" height="${H}" fill="white"/>`);
  out.push(`<text x="${W / 2}" y="20" text-anchor="middle" font-size="14" font-weight="bold">${esc(spec.title)}</text>`);
  // axes, grid, ticks
  for (const t of niceTicks(y0, y1)) {
    const y = num(sy(t));
    out.push(`<line x1="${m.left}" y1="${y}" x2="${m.left + pw}" y2="${y}" stroke="#e5e5e5"/>`);
    out.push(`<text x="${m.left - 6}" y="${y}" text-anchor="end" dominant-baseline="middle">${label(t)}</text>`);
  }
  for (const t of niceTicks(x0, x1)) {
    const x = num(sx(t));
    out.push(`<line x1="${x}" y1="${m.top}" x2="${x}" y2="${m.top + ph}" stroke="#f0f0f0"/>`);
    out.push(`<text x="${x}" y="${m.top + ph + 16}" text-anchor="middle">${label(t)}</text>`);
  }
  out.push(`<rect x="${m.left}" y="${m.top}" width="${pw}" height="${ph}" fill="none" stroke="#333"/>`);
  out.push(`<text x="${m.left + pw / 2}" y="${H - 10}" text-anchor="middle">${esc(spec.xLabel)}</text>`);
  out.push(`<text transform="translate(16 ${m.top + ph / 2}) rotate(-90)" text-anchor="middle">${esc(spec.yLabel)}</text>`);
  for (const r of spec.references ?? []) {
    const y = num(sy(r.y));
    out.push(`<line x1="${m.left}" y1="${y}" x2="${m.left + pw}" y2="${y}" stroke="#555" stroke-dasharray="2 3"/>`);
    out.push(`<text x="${m.left + pw - 4}" y="${Number(y) - 4}" text-anchor="end" fill="#555">${esc(r.label)}</text>`);
  }
  // series
  spec.series.forEach((s, k) => {
    const color = s.color ?? PALETTE[k % PALETTE.length];
    const pts = s.points.filter((p) => Number.isFinite(p.x) && Number.isFinite(p.y));
    const dash = s.dashed ? ' stroke-dasharray="6 4"' : '';
    out.push(`<polyline fill="none" stroke="${color}" stroke-width="2"${dash} points="${pts.map((p) => `${num(sx(p.x))},${num(sy(p.y))}`).join(' ')}"/>`);
    for (const p of pts) {
      const x = num(sx(p.x));
      if (p.low !== undefined && p.high !== undefined) {
        out.push(`<line x1="${x}" y1="${num(sy(p.low))}" x2="${x}" y2="${num(sy(p.high))}" stroke="${color}" stroke-width="1"/>`);
      }
      out.push(`<circle cx="${x}" cy="${num(sy(p.y))}" r="3" fill="${color}"/>`);
    }
    const ly = m.top + 8 + 18 * k;
    const lx = m.left + pw + 12;
    out.push(`<line x1="${lx}" y1="${ly}" x2="${lx + 22}" y2="${ly}" stroke="${color}" stroke-width="2"${dash}/>`);
    out.push(`<text x="${lx + 28}" y="${ly}" dominant-baseline="middle">${esc(s.label)}</text>`);
  });
  out.push('</svg>');
  return `${out.join('\n')}\n`;
}
