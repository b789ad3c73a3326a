import { el } from '../ui/dom';

// The help overlay (?): every mouse gesture and key of the cockpit in one list.

export const KEYS: [string, string][] = [
  ['Drag', 'orbit the view'],
  ['Right-drag / Shift-drag', 'pan along the ground'],
  ['Wheel', 'zoom'],
  ['Click a vehicle', 'select it (Shift adds or removes)'],
  ['Double-click / Enter', 'finish a route being drawn'],
  ['F', 'frame the selection (everything when nothing is selected)'],
  ['L', 'follow the selected vehicle (again: stop following)'],
  ['T', 'top-down map view on / off'],
  ['R', 'reset the view'],
  ['M', 'measure a distance: click two points on the ground'],
  ['I', 'focus the inspector'],
  ['/', 'filter the agent list'],
  ['Tab / Shift-Tab', 'move between panels and controls; Enter or Space opens a collapsed panel'],
  ['Esc', 'cancel the tool in use, else clear the selection; closes this help'],
  ['?', 'this help'],
];

export class Help {
  readonly root: HTMLElement;

  constructor() {
    const close = el('button', { type: 'button', text: 'Close', 'data-testid': 'help-close' });
    close.addEventListener('click', () => this.show(false));
    this.root = el(
      'div',
      { id: 'cockpit-help', role: 'dialog', 'aria-modal': 'true', 'aria-label': 'Mouse and keys', hidden: '', 'data-testid': 'help' },
      el('h2', { text: 'Mouse and keys' }),
      el('table', {}, el('tbody', {}, ...KEYS.map(([k, what]) => el('tr', {}, el('th', { text: k }), el('td', { text: what }))))),
      close,
    );
    this.root.addEventListener('click', (e) => {
      if (e.target === this.root) this.show(false);
    });
    document.body.append(this.root);
  }

  visible(): boolean {
    return !this.root.hidden;
  }

  show(on = !this.visible()): void {
    this.root.hidden = !on;
    if (on) (this.root.querySelector('button') as HTMLButtonElement).focus();
  }
}
