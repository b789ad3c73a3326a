import type { SarOperation } from '@cam/protocol';
import type { App } from '../app';
import type { Renderer } from '../render';
import { announceSar, endSar, sarCenter, searchTracks, SAR_LIMITS } from '../sar';
import { SarDraft } from '../scene/sarDraft';
import { SearchTracks } from '../scene/searchTracks';
import { el, toast } from './dom';
import { SarPick } from './sarPick';

/**
 * Enables `button` when `roles` hold one of `needed` (the hub's permission table, docs/security.md);
 * otherwise disables it with the reason as its tooltip. Unknown roles (the hub did not say yet) leave it enabled.
 */
export function gateByRoles(button: HTMLButtonElement, roles: readonly string[] | undefined, needed: readonly string[], what: string): void {
  const allowed = roles === undefined || needed.some((role) => roles.includes(role));
  button.disabled = !allowed;
  if (allowed) {
    if (button.dataset.gated) button.removeAttribute('title');
    delete button.dataset.gated;
    return;
  }
  const need = needed.length === 1 ? `role ${needed[0]}` : `one of the roles ${needed.join(', ')}`;
  button.title = `${what} needs ${need} (this tab has: ${roles.join(', ') || 'none'})`;
  button.dataset.gated = 'roles';
}

/** Roles that may publish and end SAR operations (PublishSarOperation in the hub's table). */
const SAR_ROLES = ['operator', 'service'];

// The SAR operator's panel: draw an area (a click on the ground sets the centre, a drag the
// radius, or type them), give a time window and announce it; the SAR service activates it. The
// list shows every operation with its status, coverage, units and time left, and ends one.
// The panel also keeps the search tracks of the active operations' units drawn in the scene.

const STATUS_TEXT: Record<SarOperation['status'], string> = { announced: 'announced', active: 'active', ended: 'ended' };

function numberField(name: string, value: string, min: number, max: number, label: string): HTMLInputElement {
  return el('input', { type: 'number', name, value, min: String(min), max: String(max), step: 'any', 'aria-label': label, 'data-testid': name });
}

function timeLeft(op: SarOperation, nowMs: number): string {
  if (op.end === undefined || op.status === 'ended') return '';
  const s = Math.max(0, Math.round((op.end - nowMs) / 1000));
  return s >= 60 ? `${Math.floor(s / 60)} min ${s % 60} s left` : `${s} s left`;
}

export class SarPanel {
  readonly section: HTMLElement;
  private readonly name = el('input', { type: 'text', name: 'sar-name', maxlength: '120', placeholder: 'operation name', 'aria-label': 'operation name', 'data-testid': 'sar-name' });
  private readonly east = numberField('sar-east', '0', -50_000, 50_000, 'centre east, metres');
  private readonly north = numberField('sar-north', '0', -50_000, 50_000, 'centre north, metres');
  private readonly radius = numberField('sar-radius', '250', SAR_LIMITS.radius[0], SAR_LIMITS.radius[1], 'radius, metres');
  private readonly minutes = numberField('sar-minutes', '15', SAR_LIMITS.minutes[0], SAR_LIMITS.minutes[1], 'time window, minutes');
  private readonly latlon = el('div', { class: 'row small mono', 'data-testid': 'sar-latlon' });
  private readonly message = el('div', { class: 'row small message', role: 'status', 'data-testid': 'sar-message' });
  private readonly list = el('ul', { class: 'world sar-ops', 'data-testid': 'sar-ops' });
  private readonly pickButton = el('button', { type: 'button', 'data-testid': 'sar-pick', text: 'Draw on map…' });
  /** Task the selected quadrotors as the operation's units (else the service uses its own). */
  private readonly useSelected = el('input', { type: 'checkbox', checked: '', 'data-testid': 'sar-use-selected' });
  private readonly announceButton = el('button', { type: 'button', 'data-testid': 'sar-announce', text: 'Announce' });
  /** The tab's roles as the hub reported them (undefined until it did). */
  private roles: readonly string[] | undefined;
  private readonly draft = new SarDraft();
  readonly tracks = new SearchTracks();
  private readonly pick: SarPick;
  private listKey = '';
  /** The operation this panel announced last, until the SAR service answers. */
  private pending: string | undefined;

  constructor(
    private readonly app: App,
    private readonly renderer: Renderer,
  ) {
    renderer.stage.scene.add(this.draft.group, this.tracks.group);
    this.pick = new SarPick(renderer.stage.renderer.domElement, () => renderer.stage.camera, {
      center: ([x, y]) => {
        this.east.value = String(Math.round(x));
        this.north.value = String(Math.round(y));
        this.showDraft();
      },
      radius: (m) => {
        this.radius.value = String(m);
        this.showDraft();
      },
      done: (cancelled) => {
        this.pickButton.textContent = 'Draw on map…';
        this.say(cancelled ? 'Drawing cancelled' : 'Area set: check the window, then announce');
      },
    });
    this.pickButton.addEventListener('click', () => {
      if (this.pick.isArmed) {
        this.pick.disarm();
        this.pickButton.textContent = 'Draw on map…';
        return this.say('');
      }
      this.pick.arm();
      this.pickButton.textContent = 'Cancel drawing';
      this.say('Press on the ground for the centre; drag for the radius (Esc cancels)');
    });
    for (const input of [this.east, this.north, this.radius]) input.addEventListener('input', () => this.showDraft());
    const announce = this.announceButton;
    announce.addEventListener('click', () => void this.announce());
    this.list.addEventListener('click', (ev) => {
      const button = (ev.target as HTMLElement).closest('button[data-op]') as HTMLButtonElement | null;
      if (button?.dataset.op) void this.end(button.dataset.op);
    });
    this.section = el(
      'section',
      { class: 'sar', 'data-testid': 'sar-panel' },
      el('h2', { text: 'Search and rescue' }),
      el('label', { class: 'row' }, 'Name ', this.name),
      el('div', { class: 'row' }, 'Centre E ', this.east, ' N ', this.north, ' m'),
      this.latlon,
      el('div', { class: 'row' }, 'Radius ', this.radius, ' m  Window ', this.minutes, ' min'),
      el('label', { class: 'row small' }, this.useSelected, ' task the selected quadrotors (if any)'),
      el('div', { class: 'row buttons' }, this.pickButton, announce),
      this.message,
      el('h3', { text: 'Operations' }),
      this.list,
    );
    this.showDraft(false);
    setInterval(() => this.refresh(), 250);
  }

  private say(text: string, kind: 'info' | 'error' = 'info'): void {
    this.message.textContent = text;
    this.message.dataset.kind = kind;
    if (kind === 'error') toast(text, 'error');
  }

  private position(): [number, number] {
    return [Number(this.east.value), Number(this.north.value)];
  }

  /** Updates the lat/lon readout and (unless `visible` is false) the draft circle in the scene. */
  private showDraft(visible = true): void {
    try {
      const c = sarCenter({ position: this.position(), radius: 1, minutes: 1 }, this.app.worldDescription.origin);
      this.latlon.textContent = `${c.lat.toFixed(5)}, ${c.lon.toFixed(5)}`;
    } catch {
      this.latlon.textContent = 'centre: give east and north in metres';
    }
    this.draft.set(visible ? this.position() : undefined, Number(this.radius.value));
  }

  private async announce(): Promise<void> {
    try {
      const id = await announceSar(this.app, {
        position: this.position(),
        radius: Number(this.radius.value),
        minutes: Number(this.minutes.value),
        name: this.name.value,
        units: this.useSelected.checked ? this.selectedQuadrotors() : [],
      });
      this.draft.set(undefined, 0);
      this.pending = id;
      this.say(`Announced ${id}; waiting for the SAR service`);
    } catch (err) {
      this.say((err as Error).message.replace(/^announceSar: /, ''), 'error');
    }
  }

  private selectedQuadrotors(): string[] {
    return [...this.renderer.selected].filter((id) => this.app.store.get(id)?.type === 'quadrotor').slice(0, 64);
  }

  private async end(id: string): Promise<void> {
    try {
      await endSar(this.app, id);
      this.say(`Ending ${id}`);
    } catch (err) {
      this.say((err as Error).message, 'error');
    }
  }

  private refresh(): void {
    this.tracks.update(searchTracks(this.app), (id) => {
      const r = this.app.store.get(id);
      const s = r?.track.latest();
      return s ? [s.p[0], s.p[1], s.p[2]] : r ? [...r.state.position] : undefined;
    });
    const answered = this.pending ? this.app.world.operations.get(this.pending) : undefined;
    if (answered && answered.status !== 'announced') {
      this.pending = undefined;
      this.say(answered.status === 'active' ? `${answered.id} active: ${answered.units?.length ?? 0} units searching, airspace closed` : `${answered.id} ended`);
    }
    const now = this.app.link.client?.hubNow() ?? Date.now();
    const ops = [...this.app.world.operations.values()];
    const key = `${this.app.world.version}:${Math.floor(now / 1000)}`;
    if (key === this.listKey) return;
    this.listKey = key;
    if (ops.length === 0) {
      this.list.replaceChildren(el('li', { class: 'small', text: 'No SAR operations.' }));
      return;
    }
    this.list.replaceChildren(
      ...ops.map((op) => {
        const parts = [STATUS_TEXT[op.status]];
        if (op.coverage !== undefined) parts.push(`${Math.round(op.coverage * 100)} % covered`);
        if (op.units?.length) parts.push(`${op.units.length} units`);
        const left = timeLeft(op, now);
        if (left) parts.push(left);
        const radius = op.area.kind === 'circle' ? `, r ${Math.round(op.area.radius)} m` : '';
        const li = el(
          'li',
          { class: `sar ${op.status}`, 'data-op': op.id, 'data-status': op.status },
          el('span', { text: `${op.name}${radius}: ${parts.join(', ')}`, title: op.id }),
        );
        if (op.status !== 'ended') {
          const end = el('button', { type: 'button', class: 'end', 'data-op': op.id, 'data-testid': 'sar-end', text: 'End' });
          gateByRoles(end, this.roles, SAR_ROLES, 'Ending an operation');
          li.append(' ', end);
        }
        return li;
      }),
    );
  }

  /** Disables what the tab's roles do not allow, with the reason as a tooltip. */
  applyRoles(roles: readonly string[] | undefined): void {
    this.roles = roles;
    gateByRoles(this.announceButton, roles, SAR_ROLES, 'Announcing an operation');
    for (const end of this.list.querySelectorAll<HTMLButtonElement>('button[data-op]')) gateByRoles(end, roles, SAR_ROLES, 'Ending an operation');
  }
}
