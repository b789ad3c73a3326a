import type { Vec3 } from '@cam/protocol';
import type { App } from '../app';
import type { GroundTools } from '../cockpit/groundTool';
import type { Renderer } from '../render';
import { el, toast } from '../ui/dom';
import { CONVOY_DEFAULTS, CONVOY_HELP, CONVOY_LIMITS, type FormConvoyRequest } from './convoyForm';
import { convoyWorld, disbandConvoy, formConvoy, rerouteConvoy } from './convoyActions';
import { RouteDraw } from './routeDraw';

// The convoy panel: form a convoy from the selection (leader, a route drawn on the map, speed and
// the N-convoy parameters with what they mean), start it; each convoy in the world can be
// disbanded or re-routed (draw a new route) from the same panel.

function num(name: string, value: number, [min, max]: readonly [number, number], step = 'any'): HTMLInputElement {
  return el('input', { type: 'number', name: `convoy-${name}`, value: String(value), min: String(min), max: String(max), step, 'data-testid': `convoy-${name}` });
}

function field(label: string, input: HTMLElement, help: string | undefined, unit = ''): HTMLElement {
  return el('div', { class: 'row' }, el('label', {}, `${label} `, input, unit ? ` ${unit}` : ''), ...(help ? [el('div', { class: 'small help', text: help })] : []));
}

export class ConvoyPanel {
  readonly section: HTMLElement;
  readonly draft: RouteDraw;
  private readonly members: HTMLElement;
  private readonly leader: HTMLSelectElement;
  private readonly routeInfo: HTMLElement;
  private readonly message: HTMLElement;
  private readonly list: HTMLElement;
  private readonly inputs: Record<'altitude' | 'speed' | 'beta' | 'sigma' | 'spacing' | 'minSeparation', HTMLInputElement>;
  private readonly coupling: HTMLSelectElement;
  private readonly id: HTMLInputElement;
  private route: Vec3[] = [];
  private selectionKey = '';
  private listKey = '';

  constructor(
    private readonly app: App,
    private readonly renderer: Renderer,
    tools: GroundTools,
  ) {
    this.inputs = {
      altitude: num('altitude', 300, CONVOY_LIMITS.altitude),
      speed: num('speed', 40, CONVOY_LIMITS.speed),
      beta: num('beta', CONVOY_DEFAULTS.beta, CONVOY_LIMITS.beta),
      sigma: num('sigma', CONVOY_DEFAULTS.sigma, CONVOY_LIMITS.sigma),
      spacing: num('spacing', CONVOY_DEFAULTS.spacing, CONVOY_LIMITS.spacing),
      minSeparation: num('minSeparation', CONVOY_DEFAULTS.minSeparation, CONVOY_LIMITS.minSeparation),
    };
    this.draft = new RouteDraw(tools, () => this.number('altitude'));
    renderer.stage.scene.add(this.draft.group);
    this.draft.onChange(() => this.showRoute());
    this.coupling = el('select', { name: 'coupling', 'data-testid': 'convoy-coupling' }, el('option', { value: 'mean', text: 'mean' }), el('option', { value: 'sum', text: 'sum' }));
    this.members = el('div', { class: 'row small', 'data-testid': 'convoy-members' });
    this.leader = el('select', { name: 'leader', 'data-testid': 'convoy-leader', 'aria-label': 'leader' });
    this.routeInfo = el('span', { class: 'small', 'data-testid': 'convoy-route-info', text: 'no route yet' });
    this.id = el('input', { type: 'text', name: 'convoy-id', placeholder: 'convoy-1', 'aria-label': 'convoy id', 'data-testid': 'convoy-id' });
    this.message = el('div', { class: 'row small message', role: 'status', 'data-testid': 'convoy-message' });
    this.list = el('ul', { class: 'world', 'data-testid': 'convoy-list' });
    const draw = el('button', { type: 'button', text: 'Draw route…', 'data-testid': 'convoy-draw' });
    draw.addEventListener('click', () => this.drawRoute());
    const clear = el('button', { type: 'button', text: 'Clear', 'data-testid': 'convoy-clear' });
    clear.addEventListener('click', () => {
      this.route = [];
      this.draft.clear();
      this.showRoute();
    });
    const start = el('button', { type: 'button', text: 'Start convoy', 'data-testid': 'convoy-start' });
    start.addEventListener('click', () => void this.start());
    this.section = el(
      'section',
      { 'data-testid': 'convoy-panel' },
      el('h2', { text: 'Convoy' }),
      this.members,
      el('div', { class: 'row' }, el('label', {}, 'Leader ', this.leader)),
      el('div', { class: 'row' }, el('label', {}, 'Route altitude ', this.inputs.altitude, ' m')),
      el('div', { class: 'row buttons' }, draw, clear, ' ', this.routeInfo),
      el('div', { class: 'row small help', text: 'Click waypoints on the map; double-click or Enter finishes, Esc cancels. The route starts at the leader.' }),
      field('Speed', this.inputs.speed, CONVOY_HELP.speed, 'm/s'),
      el('details', { class: 'convoy-params' },
        el('summary', { text: 'N-convoy parameters' }),
        field('Coupling β', this.inputs.beta, CONVOY_HELP.beta, '1/s'),
        field('Coupling term', this.coupling, CONVOY_HELP.coupling),
        field('σ', this.inputs.sigma, CONVOY_HELP.sigma, 'm'),
        field('Spacing', this.inputs.spacing, CONVOY_HELP.spacing, 'm'),
        field('Min separation', this.inputs.minSeparation, CONVOY_HELP.minSeparation, 'm'),
      ),
      el('div', { class: 'row' }, el('label', {}, 'Id ', this.id)),
      el('div', { class: 'row' }, start),
      this.message,
      el('h3', { text: 'Convoys' }),
      this.list,
    );
    this.list.addEventListener('click', (e) => {
      const b = (e.target as HTMLElement).closest('button');
      const id = b?.dataset.convoy;
      if (!b || !id) return;
      if (b.dataset.action === 'disband') void this.run(`Disbanded ${id}`, () => disbandConvoy(this.app, id));
      else if (b.dataset.action === 'reroute') this.drawRoute(id);
    });
    app.onWorld(() => this.refreshList());
    setInterval(() => this.refreshSelection(), 250);
    this.showRoute();
  }

  private number(name: keyof ConvoyPanel['inputs']): number {
    return Number(this.inputs[name].value);
  }

  private say(text: string, kind: 'info' | 'error' = 'info'): void {
    this.message.textContent = text;
    this.message.dataset.kind = kind;
    if (kind === 'error') toast(text, 'error');
  }

  private async run(ok: string, fn: () => Promise<unknown>): Promise<void> {
    try {
      await fn();
      this.say(ok);
    } catch (err) {
      this.say((err as Error).message, 'error');
    }
  }

  private showRoute(): void {
    const n = this.route.length;
    this.routeInfo.textContent = this.draft.drawing() ? `drawing: ${this.draft.points.length} waypoints` : n === 0 ? 'no route yet' : `${n} waypoint${n > 1 ? 's' : ''}`;
    this.routeInfo.dataset.count = String(n);
  }

  /** Draws a route: for the form, or (with a convoy id) a new route for that convoy. */
  drawRoute(convoyId?: string): void {
    const leaderId = convoyId ? this.app.world.convoys.get(convoyId)?.leaderId : this.leader.value;
    const from = leaderId ? convoyWorld(this.app).position(leaderId) : undefined;
    this.say(convoyId ? `Draw the new route of ${convoyId}: click waypoints, double-click or Enter to finish` : 'Click waypoints on the map; double-click or Enter to finish');
    this.draft.start((points) => {
      if (convoyId) {
        this.draft.clear();
        void this.run(`Re-routed ${convoyId} (${points.length} waypoints)`, () => rerouteConvoy(this.app, convoyId, points));
      } else {
        this.route = points;
        this.say(`Route: ${points.length} waypoints. Start the convoy when ready.`);
      }
      this.showRoute();
    }, from);
  }

  /** The form as a request (what Start sends). */
  request(): FormConvoyRequest {
    const members = [...this.renderer.selected];
    return {
      ...(this.id.value.trim() ? { id: this.id.value.trim() } : {}),
      members,
      ...(this.leader.value ? { leaderId: this.leader.value } : {}),
      route: this.route,
      speed: this.number('speed'),
      params: {
        beta: this.number('beta'),
        sigma: this.number('sigma'),
        spacing: this.number('spacing'),
        minSeparation: this.number('minSeparation'),
        coupling: this.coupling.value as 'sum' | 'mean',
      },
    };
  }

  private async start(): Promise<void> {
    try {
      const id = await formConvoy(this.app, this.request());
      this.route = [];
      this.draft.clear();
      this.showRoute();
      this.say(`Convoy ${id} started`);
    } catch (err) {
      this.say((err as Error).message, 'error');
    }
  }

  private refreshSelection(): void {
    const ids = [...this.renderer.selected];
    const key = ids.join(',');
    if (key === this.selectionKey) return;
    this.selectionKey = key;
    this.members.textContent = ids.length < 2 ? `Members: the selection (${ids.length}); select 2 or more vehicles (shift-click).` : `Members: the ${ids.length} selected vehicles.`;
    const keep = this.leader.value;
    const options = ids.map((id) => el('option', { value: id, text: this.app.store.get(id)?.name ?? id }));
    this.leader.replaceChildren(...options);
    if (ids.includes(keep)) this.leader.value = keep;
  }

  private refreshList(): void {
    const plans = [...this.app.world.convoys.values()];
    const key = plans.map((p) => `${p.id}:${p.status}:${p.revision}`).join('|');
    if (key === this.listKey) return;
    this.listKey = key;
    if (plans.length === 0) {
      this.list.replaceChildren(el('li', { class: 'small', text: 'No convoys.' }));
      return;
    }
    this.list.replaceChildren(
      ...plans.map((p) => {
        const live = p.status !== 'disbanded' && p.status !== 'arrived';
        return el(
          'li',
          { class: 'convoy', 'data-convoy': p.id },
          `${p.id}: ${p.status}, ${p.members.length} members, leader ${this.app.store.get(p.leaderId)?.name ?? p.leaderId}, revision ${p.revision}${p.avoiding?.length ? `, avoiding ${p.avoiding.join(', ')}` : ''} `,
          ...(live
            ? [
                el('button', { type: 'button', text: 'Re-route…', 'data-action': 'reroute', 'data-convoy': p.id, 'data-testid': `convoy-reroute-${p.id}` }),
                el('button', { type: 'button', text: 'Disband', 'data-action': 'disband', 'data-convoy': p.id, 'data-testid': `convoy-disband-${p.id}` }),
              ]
            : []),
        );
      }),
    );
  }
}
