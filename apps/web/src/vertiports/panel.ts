import type { Vertiport } from '@cam/protocol';
import { el, toast } from '../ui/dom';

// The vertiports section of the side panel: each vertiport with its pads (status) and queue length, and
// a form that announces a new vertiport (name, place, pads) for the vertiport service to schedule.

export interface NewVertiport {
  name: string;
  lat: number;
  lon: number;
  pads: number;
}

export class VertiportPanel {
  readonly root: HTMLElement;
  private readonly list: HTMLElement;

  constructor(private readonly spawn: (v: NewVertiport) => Promise<void>) {
    this.list = el('div', { 'data-testid': 'vertiport-list' });
    const name = el('input', { name: 'vp-name', value: 'Pier 39', 'aria-label': 'vertiport name' });
    const lat = el('input', { name: 'vp-lat', value: '37.8087', size: '8', 'aria-label': 'latitude' });
    const lon = el('input', { name: 'vp-lon', value: '-122.4098', size: '9', 'aria-label': 'longitude' });
    const pads = el('input', { name: 'vp-pads', value: '2', size: '2', type: 'number', min: '1', max: '8', 'aria-label': 'pads' });
    const add = el('button', { 'data-testid': 'vertiport-add', text: 'Add vertiport' });
    add.addEventListener('click', () => {
      const v = { name: name.value.trim(), lat: Number(lat.value), lon: Number(lon.value), pads: Math.round(Number(pads.value)) };
      if (!v.name) return toast('vertiport: name: give a name', 'error');
      if (!(Math.abs(v.lat) <= 90) || !(Math.abs(v.lon) <= 180)) return toast('vertiport: lat/lon: out of range', 'error');
      if (!(v.pads >= 1 && v.pads <= 8)) return toast('vertiport: pads: 1 to 8', 'error');
      this.spawn(v).then(() => toast(`vertiport ${v.name} announced`), (e: Error) => toast(e.message, 'error'));
    });
    this.root = el('section', { class: 'panel', 'data-testid': 'vertiports' },
      el('h2', { text: 'Vertiports' }), this.list, el('div', {}, name, lat, lon, pads, add));
  }

  show(vertiports: readonly Vertiport[]): void {
    this.list.replaceChildren(...vertiports.map((v) => {
      const pads = v.pads.map((p) => el('span', { class: `pad pad-${p.status}`, title: `${p.id}: ${p.status}${p.agentId ? ` (${p.agentId})` : ''}`, text: p.status[0].toUpperCase() }));
      const holding = v.queue.filter((q) => q.holding).length;
      return el('div', { 'data-testid': `vertiport-${v.id}` }, el('strong', { text: v.name }), ' ', ...pads,
        el('span', { 'data-testid': 'queue', text: ` queue ${v.queue.length}${holding ? ` (${holding} holding)` : ''}` }));
    }));
  }
}
