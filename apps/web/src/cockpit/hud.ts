import { el } from '../ui/dom';
import { clockText, distanceText, durationText, enuText, latLonText } from './format';

// The cockpit bar, top left: hub time (and the recording's time in a replay), the ground position
// under the cursor in ENU and lat/lon, the last measured distance, and the view buttons.

export interface HudButtons {
  follow(): void;
  frame(): void;
  top(): void;
  reset(): void;
  measure(): void;
  help(): void;
}

export class Hud {
  readonly root: HTMLElement;
  private readonly clock: HTMLElement;
  private readonly replay: HTMLElement;
  private readonly cursor: HTMLElement;
  private readonly distance: HTMLElement;
  readonly buttons: Record<keyof HudButtons, HTMLButtonElement>;

  constructor(actions: HudButtons) {
    const b = (key: keyof HudButtons, text: string, title: string) => {
      const button = el('button', { type: 'button', text, title, 'data-testid': `view-${key}` });
      button.addEventListener('click', () => actions[key]());
      return button;
    };
    this.buttons = {
      follow: b('follow', 'Follow', 'follow the selected vehicle (L)'),
      frame: b('frame', 'Frame', 'frame the selection (F)'),
      top: b('top', 'Top', 'top-down map view (T)'),
      reset: b('reset', 'Reset', 'reset the view (R)'),
      measure: b('measure', 'Measure', 'measure a distance on the ground (M)'),
      help: b('help', '?', 'mouse and keys (?)'),
    };
    this.clock = el('span', { class: 'mono', 'data-testid': 'hub-time', title: 'hub time' });
    this.replay = el('span', { class: 'mono', 'data-testid': 'replay-clock', hidden: '' });
    this.cursor = el('span', { class: 'mono', 'data-testid': 'cursor', text: 'cursor: –' });
    this.distance = el('span', { class: 'mono', 'data-testid': 'distance', hidden: '' });
    this.root = el(
      'div',
      { id: 'cockpit-hud', role: 'toolbar', 'aria-label': 'view' },
      el('div', { class: 'hud-line' }, this.clock, this.replay, ...Object.values(this.buttons)),
      el('div', { class: 'hud-line' }, this.cursor, this.distance),
    );
    document.body.append(this.root);
  }

  setClock(hubMs: number, replay: { time: number; duration: number; logStart: number } | undefined): void {
    this.clock.textContent = `hub ${clockText(hubMs)}`;
    this.replay.hidden = !replay;
    if (replay) this.replay.textContent = `recording ${durationText(replay.time)} / ${durationText(replay.duration)}`;
  }

  setCursor(enu: [number, number] | undefined, geo: { lat: number; lon: number } | undefined): void {
    this.cursor.textContent = enu && geo ? `cursor ${enuText(enu)} · ${latLonText(geo.lat, geo.lon)}` : 'cursor: –';
  }

  setDistance(metres: number | undefined, measuring: boolean): void {
    this.distance.hidden = metres === undefined && !measuring;
    this.distance.textContent = metres === undefined ? 'click two points on the ground' : `distance ${distanceText(metres)}`;
    this.buttons.measure.setAttribute('aria-pressed', String(measuring));
  }

  setState(following: boolean, top: boolean): void {
    this.buttons.follow.setAttribute('aria-pressed', String(following));
    this.buttons.top.setAttribute('aria-pressed', String(top));
  }
}
