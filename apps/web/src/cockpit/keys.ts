// The cockpit's keys (see help.ts). Ignored while typing in a field, so names and numbers can be typed.

export interface KeyActions {
  follow(): void;
  frame(): void;
  top(): void;
  reset(): void;
  measure(): void;
  help(): void;
  inspector(): void;
  filter(): void;
  helpVisible(): boolean;
  closeHelp(): void;
}

function typing(target: EventTarget | null): boolean {
  const t = target as HTMLElement | null;
  if (!t) return false;
  return t.isContentEditable || t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT';
}

export function installKeys(a: KeyActions): void {
  window.addEventListener('keydown', (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key === 'Escape' && a.helpVisible()) {
      e.stopImmediatePropagation();
      a.closeHelp();
      return;
    }
    if (typing(e.target)) return;
    const key = e.key.length === 1 ? e.key.toLowerCase() : e.key;
    const run: Record<string, () => void> = { f: a.frame, l: a.follow, t: a.top, r: a.reset, m: a.measure, i: a.inspector, '/': a.filter, '?': a.help };
    const fn = run[key];
    if (!fn) return;
    e.preventDefault();
    fn();
  }, { capture: true });
}
