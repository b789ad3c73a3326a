import { describe, expect, it } from 'vitest';
import { linePlot, niceTicks } from '../src/runner/svgPlot';

describe('svg line plot', () => {
  it('picks 1-2-5 ticks that cover the range', () => {
    expect(niceTicks(0, 2)).toEqual([0, 0.5, 1, 1.5, 2]);
    expect(niceTicks(3, 97)).toEqual([20, 40, 60, 80]);
    expect(niceTicks(-1, 1, 4)).toEqual([-1, -0.5, 0, 0.5, 1]);
  });

  it('draws each series as a polyline scaled into the plot area, with whiskers, legend and references', () => {
    const svg = linePlot({
      title: 'a < b',
      xLabel: 'x',
      yLabel: 'y',
      width: 400,
      height: 300,
      yMin: 0,
      yMax: 10,
      series: [
        { label: 'one', points: [{ x: 0, y: 0 }, { x: 1, y: 10, low: 5, high: 10 }] },
        { label: 'two', dashed: true, points: [{ x: 0, y: 5 }, { x: 1, y: NaN }] },
      ],
      references: [{ y: 3, label: 'limit' }],
    });
    expect(svg.startsWith('<svg xmlns="http://www.w3.org/2000/svg" width="400" height="300"')).toBe(true);
    expect(svg).toContain('a &lt; b');
    // plot area: left 64, right 400 - 180 = 220, top 36, bottom 300 - 48 = 252
    expect(svg).toContain('points="64,252 220,36"');
    expect(svg).toContain('<line x1="220" y1="144" x2="220" y2="36"'); // whisker 5..10
    expect(svg).toContain('points="64,144"'); // NaN point left out
    expect(svg).toContain('stroke-dasharray="6 4"');
    expect(svg).toContain('>limit</text>');
    expect(svg.match(/<polyline/g)).toHaveLength(2);
    expect(svg.trim().endsWith('</svg>')).toBe(true);
  });

  it('refuses a series with no finite point, naming it', () => {
    expect(() => linePlot({ title: 't', xLabel: 'x', yLabel: 'y', series: [{ label: 'empty', points: [{ x: 0, y: NaN }] }] })).toThrow("series 'empty' has no finite point");
  });
});
