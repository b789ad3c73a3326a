import { el } from '../ui/dom';
import { enuText, fmt, latLonText } from './format';
import type { Inspection } from './inspect';

// The inspector panel: everything about the selected agent, refreshed a few times a second.
// Each value sits in an element with a data-field attribute, so tests read what is shown.

const OWNER_KIND: Record<string, string> = { tab: 'browser tab', worker: 'headless worker', service: 'service', bridge: 'bridge', external: 'program', replay: 'replay' };

export class InspectorPanel {
  readonly section: HTMLElement;
  private readonly body: HTMLElement;
  private readonly follow: HTMLButtonElement;

  constructor(actions: { follow(): void; frame(): void }) {
    this.body = el('div', { class: 'inspector', 'data-testid': 'inspector-body', tabindex: '-1' });
    this.follow = el('button', { type: 'button', text: 'Follow (L)', 'data-testid': 'inspector-follow' });
    this.follow.addEventListener('click', () => actions.follow());
    const frame = el('button', { type: 'button', text: 'Frame (F)', 'data-testid': 'inspector-frame' });
    frame.addEventListener('click', () => actions.frame());
    this.section = el('section', { 'data-testid': 'inspector' }, el('h2', { text: 'Inspector' }), this.body, el('div', { class: 'row buttons' }, this.follow, frame));
  }

  focus(): void {
    this.section.classList.remove('collapsed');
    this.body.focus();
  }

  show(i: Inspection | undefined, selectedCount: number, following: boolean): void {
    this.follow.textContent = following ? 'Stop following (L)' : 'Follow (L)';
    this.follow.setAttribute('aria-pressed', String(following));
    if (!i) {
      this.body.replaceChildren(el('div', { class: 'small', text: selectedCount > 1 ? `${selectedCount} vehicles selected: select one to inspect it.` : 'Select a vehicle to inspect it.' }));
      return;
    }
    const rows: [string, string, string][] = [
      ['name', 'Name', `${i.name} (${i.type})`],
      ['id', 'Id', i.id],
      ['owner', 'Owner', i.owned ? `${i.ownerId} (this tab)` : i.ownerId],
      ['ownerKind', 'Owner kind', OWNER_KIND[i.ownerKind] ?? i.ownerKind],
      ['mode', 'Mode', i.mode],
      ['command', 'Command', commandText(i)],
      ['enu', 'ENU', enuText(i.position)],
      ['geodetic', 'Lat/lon/alt', `${latLonText(i.geodetic.lat, i.geodetic.lon)} ${fmt(i.geodetic.alt)} m`],
      ['speed', 'Speed', `${fmt(i.speed)} m/s (ground ${fmt(i.groundSpeed)})`],
      ['heading', 'Heading', i.heading === undefined ? '– (hovering)' : `${fmt(i.heading, 0)}°`],
      ['climb', 'Climb rate', `${fmt(i.climbRate)} m/s`],
      ['epoch', 'Epoch', String(i.epoch)],
      ['age', 'Last state', i.ageS === undefined ? '…' : `${fmt(i.ageS)} s ago (t = ${fmt(i.stateT)} s)`],
    ];
    if (i.convoy) {
      const c = i.convoy;
      rows.push(['convoy', 'Convoy', `${c.id} (${c.status})`], ['role', 'Role', c.role]);
      rows.push(['neighbours', `Within σ ${fmt(c.sigma, 0)} m`, c.neighbours.length === 0 ? 'none' : c.neighbours.map((n) => `${n.id} ${fmt(n.distance, 0)} m`).join(', ')]);
    }
    this.body.replaceChildren(
      el('table', { class: 'kv' }, el('tbody', {}, ...rows.map(([field, label, value]) => el('tr', {}, el('th', { text: label }), el('td', { text: value, 'data-field': field }))))),
    );
  }
}

function commandText(i: Inspection): string {
  const c = i.command;
  if (!c) return 'none';
  if (c.kind === 'waypoints') return `waypoints: ${c.waypoints?.length ?? 0} (drawn)`;
  if (c.kind === 'convoy') return `convoy ${c.convoyId}`;
  if (c.kind === 'takeoff') return `take off to ${c.altitude} m`;
  return c.kind;
}
