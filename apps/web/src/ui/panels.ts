import type { Command, VehicleType } from '@cam/protocol';
import type { App } from '../app';
import type { LinkStatus } from '../net/hubLink';
import type { Renderer } from '../render';
import type { AgentRecord } from '../store';
import { AgentOrder, speedOf, type SortKey } from './agentOrder';
import { AgentRows, filterWords, matchesFilter, ownerLabel, rowView } from './agentRows';
import { el, toast } from './dom';
import type { Input } from './input';
import { gateByRoles, SarPanel } from './sarPanel';
import { ConflictPanel } from './conflictPanel';

// The side panels: connection, spawn, selection and commands, the agent list, world events
// and view options. Lists refresh a few times a second, not every frame.

const STATUS_TEXT: Record<LinkStatus, string> = {
  connecting: 'Connecting to the hub…',
  connected: 'Connected',
  reconnecting: 'Connection lost — reconnecting…',
  disconnected: 'Disconnected from the hub',
  unreachable: 'Hub unreachable',
};

const AGENT_COLUMNS: [SortKey, string][] = [['name', 'Agent'], ['type', 'Type'], ['owner', 'Owner'], ['mode', 'Mode'], ['speed', 'm/s']];

function sortText(r: AgentRecord, key: Exclude<SortKey, 'speed'>): string {
  return key === 'owner' ? ownerLabel(r) : key === 'type' ? r.type : key === 'mode' ? r.mode : r.name;
}

function numberInput(name: string, value: string, attrs: Record<string, string> = {}): HTMLInputElement {
  return el('input', { type: 'number', name, value, step: 'any', ...attrs });
}

export class Panels {
  private readonly root: HTMLElement;
  private readonly banner: HTMLElement;
  private statusPill!: HTMLElement;
  private principalLine!: HTMLElement;
  private agentRows!: AgentRows;
  private agentCount!: HTMLElement;
  private selectionInfo!: HTMLElement;
  private commandMessage!: HTMLElement;
  private altitude!: HTMLInputElement;
  private zonesList!: HTMLElement;
  private eventsList!: HTMLElement;
  private statsLine!: HTMLElement;
  private onlyMine!: HTMLInputElement;
  private filter!: HTMLInputElement;
  private sort: { key: SortKey; dir: number } = { key: 'name', dir: 1 };
  private sar!: SarPanel;
  /** Buttons the hub's permission table gates: the roles that may use each, and what it does. */
  private readonly gated: { button: HTMLButtonElement; roles: readonly string[]; what: string }[] = [];
  private listVersion = '';
  private readonly order = new AgentOrder(sortText);
  private worldVersion = -1;
  private eventsVersion = -1;

  constructor(
    private readonly app: App,
    private readonly renderer: Renderer,
    private readonly input: Input,
  ) {
    this.root = document.getElementById('panels')!;
    this.banner = document.getElementById('banner')!;
    this.build();
    app.onStatus((s, detail) => this.showStatus(s, detail));
    this.showStatus(app.link.status, '');
    setInterval(() => this.refresh(), 250);
  }

  private section(title: string, ...children: (Node | string)[]): HTMLElement {
    const s = el('section', {}, el('h2', { text: title }), ...children);
    this.root.append(s);
    return s;
  }

  private build(): void {
    // Connection and identity.
    this.statusPill = el('span', { class: 'pill', 'data-testid': 'status' });
    const name = el('input', { type: 'text', value: this.app.identity.name, maxlength: '80', 'aria-label': 'display name' });
    name.addEventListener('change', () => this.app.identity.setName(name.value));
    // The access token (kept in this browser) and who the hub says this tab is.
    const token = el('input', { type: 'password', name: 'token', placeholder: 'none: anonymous', autocomplete: 'off', 'aria-label': 'access token', 'data-testid': 'token' });
    const useToken = el('button', { type: 'button', 'data-testid': 'use-token', text: 'Use' });
    useToken.addEventListener('click', () => {
      void this.app.link.useToken(token.value);
      token.value = '';
    });
    this.principalLine = el('div', { class: 'row small', 'data-testid': 'principal' });
    this.section(
      'CAM Sim',
      el('div', { class: 'row' }, this.statusPill),
      el('div', { class: 'row small' }, 'Owner ', el('code', { text: this.app.ownerId })),
      el('label', { class: 'row' }, 'Name ', name),
      this.principalLine,
      el('label', { class: 'row' }, 'Token ', token, ' ', useToken),
    );

    // Spawn.
    const type = el('select', { name: 'type' }, el('option', { value: 'vtol', text: 'VTOL air taxi' }), el('option', { value: 'quadrotor', text: 'Quadrotor' }));
    const count = numberInput('count', '1', { min: '1', max: '500', step: '1' });
    const where = el('select', { name: 'where' }, el('option', { value: 'random', text: 'near the ballpark' }), el('option', { value: 'click', text: 'click on the map' }), el('option', { value: 'point', text: 'at a point' }));
    const px = numberInput('x', '0');
    const py = numberInput('y', '0');
    const pz = numberInput('z', '100');
    const point = el('div', { class: 'row point', hidden: '' }, 'E ', px, ' N ', py, ' Up ', pz);
    where.addEventListener('change', () => (point.hidden = where.value !== 'point'));
    const go = el('button', { type: 'button', 'data-testid': 'spawn', text: 'Spawn' });
    go.addEventListener('click', () => {
      const n = Math.max(1, Math.min(500, Math.floor(Number(count.value) || 1)));
      const t = type.value as VehicleType;
      if (where.value === 'click') {
        this.input.armSpawn(t, n);
        toast('Click on the ground where the vehicles should appear');
        return;
      }
      const at: [number, number, number] | undefined = where.value === 'point' ? [Number(px.value), Number(py.value), Number(pz.value)] : undefined;
      void this.spawnMany(t, n, at);
    });
    // Announce and PublishStates need an owner role: a tab is a pilot.
    this.gated.push({ button: go, roles: ['pilot'], what: 'Spawning' });
    this.section('Spawn', el('div', { class: 'row' }, type, ' × ', count), el('div', { class: 'row' }, 'Where ', where), point, el('div', { class: 'row' }, go));

    // Selection and commands.
    this.selectionInfo = el('div', { class: 'row small', text: 'Nothing selected: click a vehicle (shift adds).' });
    this.altitude = numberInput('altitude', '120', { min: '1', max: '3000' });
    // SendCommand and RemoveAgent: a pilot its own agents, an operator any.
    const button = (label: string, testid: string, fn: () => void) => {
      const b = el('button', { type: 'button', 'data-testid': testid, text: label });
      b.addEventListener('click', fn);
      this.gated.push({ button: b, roles: ['pilot', 'operator'], what: testid === 'remove' ? 'Removing' : 'Commanding' });
      return b;
    };
    this.commandMessage = el('div', { class: 'row small message', role: 'status', 'data-testid': 'command-message' });
    this.section(
      'Command',
      this.selectionInfo,
      el('div', { class: 'row' }, 'Altitude ', this.altitude, ' m'),
      el(
        'div',
        { class: 'row buttons' },
        button('Fly here…', 'fly', () => {
          if (this.renderer.selected.size === 0) return this.say('Select a vehicle first', 'error');
          this.input.armFlyTo();
          this.say('Click on the ground to send the selection there');
        }),
        button('Hold', 'hold', () => void this.commandSelected(() => ({ kind: 'hold' }))),
        button('Take off', 'takeoff', () => void this.commandSelected(() => ({ kind: 'takeoff', altitude: this.altitudeValue() }))),
        button('Land', 'land', () => void this.commandSelected(() => ({ kind: 'land' }))),
        button('Remove', 'remove', () => void this.removeSelected()),
      ),
      this.commandMessage,
    );

    // Search and rescue: the operator's panel (its own module).
    this.sar = new SarPanel(this.app, this.renderer);
    this.root.append(this.sar.section);
    this.root.append(new ConflictPanel(this.app).section);

    // Agents.
    this.agentCount = el('span', { class: 'small', 'data-testid': 'agent-count' });
    this.onlyMine = el('input', { type: 'checkbox' });
    this.onlyMine.addEventListener('change', () => this.refresh());
    const agentBody = el('tbody');
    this.agentRows = new AgentRows(agentBody);
    // Filter (name, id, owner, type or mode) and sort (click a heading; again: the other way).
    this.filter = el('input', { type: 'search', placeholder: 'filter: name, owner, mode…', 'aria-label': 'filter agents', 'data-testid': 'agent-filter' });
    this.filter.addEventListener('input', () => this.refresh());
    const heads = AGENT_COLUMNS.map(([key, label]) => {
      const th = el('th', { text: label, class: 'sortable', tabindex: '0', 'data-sort': key, 'aria-sort': key === this.sort.key ? 'ascending' : 'none' });
      const sortBy = () => {
        this.sort = { key, dir: this.sort.key === key ? -this.sort.dir : 1 };
        for (const h of heads) h.setAttribute('aria-sort', h.dataset.sort === key ? (this.sort.dir > 0 ? 'ascending' : 'descending') : 'none');
        this.refresh();
      };
      th.addEventListener('click', sortBy);
      th.addEventListener('keydown', (e) => (e.key === 'Enter' || e.key === ' ') && (e.preventDefault(), sortBy()));
      return th;
    });
    const table = el('table', { class: 'agents', 'data-testid': 'agent-table' }, el('thead', {}, el('tr', {}, ...heads)), agentBody);
    agentBody.addEventListener('click', (ev) => {
      const row = (ev.target as HTMLElement).closest('tr');
      const id = row?.dataset.id;
      if (!id) return;
      this.input.select(id, (ev as MouseEvent).shiftKey);
    });
    this.section('Agents', el('div', { class: 'row' }, this.filter), el('div', { class: 'row small' }, this.agentCount, ' ', el('label', {}, this.onlyMine, ' only this tab')), el('div', { class: 'scroll' }, table));

    // World events.
    this.zonesList = el('ul', { class: 'world' });
    this.eventsList = el('ul', { class: 'events' });
    this.section('World', this.zonesList, el('h3', { text: 'Events' }), el('div', { class: 'scroll short' }, this.eventsList));

    // View.
    const size = el('select', {}, el('option', { value: '14', text: 'at least 14 px' }), el('option', { value: '28', text: 'at least 28 px' }), el('option', { value: '0', text: 'true size' }));
    size.addEventListener('change', () => (this.renderer.fleet.minPixels = Number(size.value)));
    const trails = el('input', { type: 'checkbox', checked: '' });
    trails.addEventListener('change', () => (this.renderer.trails.enabled = trails.checked));
    const labels = el('input', { type: 'checkbox', checked: '' });
    labels.addEventListener('change', () => (this.renderer.labelsEnabled = labels.checked));
    this.statsLine = el('div', { class: 'row small mono' });
    this.section('View', el('div', { class: 'row' }, 'Vehicles ', size), el('div', { class: 'row' }, el('label', {}, trails, ' trails'), ' ', el('label', {}, labels, ' labels')), this.statsLine);
  }

  private altitudeValue(): number {
    const a = Number(this.altitude.value);
    return Number.isFinite(a) && a > 0 ? a : 120;
  }

  say(message: string, kind: 'info' | 'error' = 'info'): void {
    this.commandMessage.textContent = message;
    this.commandMessage.dataset.kind = kind;
    if (kind === 'error') toast(message, 'error');
  }

  /** Asks the hub who this tab is (after each connect, so a new token shows at once). */
  private async showPrincipal(): Promise<void> {
    try {
      const p = await this.app.link.whoami();
      this.principalLine.textContent = `${p.anonymous ? 'Anonymous' : `Signed in as ${p.sub}`} · roles: ${p.roles.join(', ') || 'none'}`;
      this.principalLine.dataset.sub = p.sub;
      this.principalLine.dataset.roles = p.roles.join(',');
      this.applyRoles(p.roles);
    } catch (error) {
      this.principalLine.textContent = `Identity unknown: ${(error as Error).message}`;
      delete this.principalLine.dataset.sub;
      delete this.principalLine.dataset.roles;
    }
  }

  /** Disables what the roles do not allow (the hub would refuse it), with the reason as the tooltip. */
  private applyRoles(roles: readonly string[] | undefined): void {
    for (const { button, roles: needed, what } of this.gated) gateByRoles(button, roles, needed, what);
    this.sar.applyRoles(roles);
  }

  private showStatus(s: LinkStatus, detail: string): void {
    if (s === 'connected' || s === 'unreachable') void this.showPrincipal();
    this.statusPill.textContent = STATUS_TEXT[s];
    this.statusPill.dataset.status = s;
    this.statusPill.title = detail;
    const problem = s === 'unreachable' || s === 'reconnecting' || s === 'disconnected';
    this.banner.hidden = !problem;
    if (problem) this.banner.textContent = `${STATUS_TEXT[s]}${detail ? ` — ${detail}` : ''}. Own vehicles keep flying here and are published again once the hub is back.`;
  }

  async spawnMany(type: VehicleType, n: number, at?: [number, number, number]): Promise<void> {
    // Several at one point: a square pattern 25 m apart, so they do not overlap.
    const side = Math.ceil(Math.sqrt(n));
    const positions = Array.from({ length: n }, (_, i): [number, number, number] | undefined =>
      at ? [at[0] + ((i % side) - (side - 1) / 2) * 25, at[1] + (Math.floor(i / side) - (side - 1) / 2) * 25, at[2]] : undefined,
    );
    let ok = 0;
    let failure: Error | undefined;
    // A few announcements in flight at a time: fast for hundreds, without flooding the hub.
    for (let i = 0; i < n && !failure; i += 20) {
      const results = await Promise.allSettled(positions.slice(i, i + 20).map((position) => this.app.spawn({ type, position })));
      for (const r of results) {
        if (r.status === 'fulfilled') ok++;
        else failure ??= r.reason as Error;
      }
    }
    if (failure) this.say(`Spawn refused: ${failure.message}`, 'error');
    if (ok > 0) toast(`Spawned ${ok} ${type === 'vtol' ? 'VTOL air taxi' : 'quadrotor'}${ok > 1 ? 's' : ''}`);
  }

  async commandSelected(build: (r: AgentRecord) => Command): Promise<void> {
    const ids = [...this.renderer.selected];
    if (ids.length === 0) return this.say('Select a vehicle first', 'error');
    const results = await Promise.allSettled(
      ids.map((id) => {
        const r = this.app.store.get(id);
        if (!r) return Promise.reject(new Error(`${id} is gone`));
        return this.app.command(id, build(r));
      }),
    );
    const failed = results.filter((x): x is PromiseRejectedResult => x.status === 'rejected');
    if (failed.length > 0) this.say(`Hub refused ${failed.length} of ${ids.length}: ${(failed[0].reason as Error).message}`, 'error');
    else this.say(`Sent to ${ids.length} vehicle${ids.length > 1 ? 's' : ''}`);
  }

  private async removeSelected(): Promise<void> {
    const ids = [...this.renderer.selected];
    if (ids.length === 0) return this.say('Select a vehicle first', 'error');
    for (const id of ids) {
      try {
        await this.app.remove(id);
        this.renderer.selected.delete(id);
      } catch (err) {
        return this.say((err as Error).message, 'error');
      }
    }
    this.say(`Removed ${ids.length}`);
  }

  private refresh(): void {
    const sel = this.renderer.selected;
    for (const id of [...sel]) if (!this.app.store.get(id)) sel.delete(id);
    if (sel.size === 0) this.selectionInfo.textContent = 'Nothing selected: click a vehicle (shift adds).';
    else if (sel.size === 1) {
      const r = this.app.store.get([...sel][0])!;
      this.selectionInfo.textContent = `${r.name} (${r.type}, ${ownerLabel(r)}), ${r.mode}, ${speedOf(r).toFixed(1)} m/s`;
    } else this.selectionInfo.textContent = `${sel.size} vehicles selected`;

    const all = [...this.app.store.all()];
    const words = filterWords(this.filter.value);
    const records = all.filter((r) => (!this.onlyMine.checked || r.owned) && matchesFilter(r, words));
    const { key, dir } = this.sort;
    // A word filter can match a mode, which changes without the membership: no reuse then ('').
    const sorted = this.order.order(records, key, dir, words.length > 0 ? '' : `${this.app.store.membership}|${this.onlyMine.checked}`);
    this.agentCount.textContent = records.length === all.length ? `${all.length} agents` : `${records.length} of ${all.length} agents`;
    // Long lists: the first 300 rows in the chosen order (the filter finds the others).
    const shown = sorted.slice(0, this.agentRows.max);
    const version = `${key}${dir}|` + shown.map((r) => `${r.id}:${r.mode}:${r.ownerId}:${sel.has(r.id) ? 1 : 0}:${speedOf(r).toFixed(0)}`).join('|');
    if (version !== this.listVersion) {
      this.listVersion = version;
      // Rows are reused in place; only the cells that differ are written.
      this.agentRows.show(shown.map((r) => rowView(r, sel.has(r.id))));
    }

    const w = this.app.world;
    if (w.version !== this.worldVersion) {
      this.worldVersion = w.version;
      const items: HTMLElement[] = [];
      for (const z of w.zones.values()) items.push(el('li', { class: z.active ? 'zone' : 'zone off', text: `No-fly ${z.id}: ${z.area.kind}, ${z.floor}–${z.ceiling} m${z.active ? '' : ' (lifted)'}${z.reason ? ` — ${z.reason}` : ''}` }));
      for (const o of w.operations.values()) items.push(el('li', { class: 'sar', text: `SAR ${o.name}: ${o.status}${o.coverage !== undefined ? `, ${Math.round(o.coverage * 100)} % covered` : ''}${o.units ? `, ${o.units.length} units` : ''}` }));
      for (const c of w.convoys.values()) items.push(el('li', { class: 'convoy', text: `Convoy ${c.id}: ${c.status}, ${c.members.length} members, revision ${c.revision}${c.avoiding?.length ? `, avoiding ${c.avoiding.join(', ')}` : ''}` }));
      if (items.length === 0) items.push(el('li', { class: 'small', text: 'No no-fly zones, SAR operations or convoys.' }));
      this.zonesList.replaceChildren(...items);
    }
    if (this.app.events.version !== this.eventsVersion) {
      this.eventsVersion = this.app.events.version;
      const recent = this.app.events.items.slice(-40).reverse();
      this.eventsList.replaceChildren(...recent.map((e) => el('li', { class: e.kind, text: `${new Date(e.at).toLocaleTimeString()} ${e.text}` })));
    }
    const s = this.renderer.stats;
    this.statsLine.textContent = `${s.fps} fps · ${s.agentsDrawn} drawn · ${s.drawCalls} draw calls · update ${s.updateMedianMs.toFixed(2)} ms`;
  }
}
