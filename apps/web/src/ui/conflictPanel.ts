import type { App } from '../app';
import { el } from './dom';
import { CONFLICT_BANDS, conflictColor, timeToConflict } from '../conflicts/advisories';

// The conflicts panel: the conflict service's latest advisory as a list (pair, time to conflict,
// distance at closest approach, manoeuvres), coloured as the lines in the scene. Refreshed a few
// times a second.

const hex = (c: number) => `#${c.toString(16).padStart(6, '0')}`;

export class ConflictPanel {
  readonly section: HTMLElement;
  private readonly list: HTMLElement;
  private readonly summary: HTMLElement;
  private shown = '';

  constructor(private readonly app: App) {
    this.summary = el('div', { class: 'row small', 'data-testid': 'conflicts-summary', text: 'No conflict service heard.' });
    this.list = el('ul', { class: 'list', 'data-testid': 'conflicts-list' });
    const legend = el('div', { class: 'row small' }, ...CONFLICT_BANDS.map((b) => el('span', { style: `color:${hex(b.color)};margin-right:0.6em`, text: `■ ${b.label}` })));
    this.section = el('section', { 'data-testid': 'conflicts-panel' }, el('h2', { text: 'Conflicts' }), this.summary, legend, this.list);
    setInterval(() => this.refresh(), 300);
  }

  private refresh(): void {
    const a = this.app.advisories.current(performance.now());
    const key = a ? `${this.app.advisories.version}` : 'none';
    if (key === this.shown) return;
    this.shown = key;
    this.list.replaceChildren();
    if (!a) {
      this.summary.textContent = 'No conflict predicted (or no conflict service running).';
      return;
    }
    const losses = a.conflicts.filter((c) => c.loss).length;
    this.summary.textContent = `${a.conflicts.length} conflict(s), ${losses} loss(es) of separation; ${a.resolutions.length} manoeuvre(s); rpz ${a.rpz} m, hpz ${a.hpz} m, lookahead ${a.lookahead} s`;
    const name = (id: string) => this.app.store.get(id)?.name ?? id;
    const rows = [...a.conflicts].sort((x, y) => timeToConflict(x) - timeToConflict(y)).slice(0, 50);
    for (const c of rows) {
      const when = c.loss ? 'loss now' : `in ${timeToConflict(c).toFixed(1)} s`;
      this.list.append(
        el('li', { 'data-testid': 'conflict-row', style: `border-left:4px solid ${hex(conflictColor(c))};padding-left:4px` }, `${name(c.a)} – ${name(c.b)}: ${when}, closest ${c.dcpa.toFixed(0)} m in ${c.tcpa.toFixed(1)} s`),
      );
    }
    if (a.conflicts.length > rows.length) this.list.append(el('li', { class: 'small', text: `… and ${a.conflicts.length - rows.length} more` }));
  }
}
