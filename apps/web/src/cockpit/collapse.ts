// Every panel section collapses: its heading becomes a button (click, Enter or Space) with
// aria-expanded; sections added later (by other modules) get the same, through a MutationObserver.
// The collapsed set is kept in localStorage so a reload keeps the layout.

const KEY = 'cam.collapsed';

function load(): Set<string> {
  try {
    return new Set(JSON.parse(localStorage.getItem(KEY) ?? '[]') as string[]);
  } catch {
    return new Set();
  }
}

export function makeCollapsible(root: HTMLElement): void {
  const collapsed = load();
  const save = () => localStorage.setItem(KEY, JSON.stringify([...collapsed]));
  const wire = (section: HTMLElement) => {
    const h = section.querySelector(':scope > h2') as HTMLElement | null;
    if (!h || h.dataset.collapsible) return;
    h.dataset.collapsible = '1';
    const title = h.textContent ?? '';
    h.tabIndex = 0;
    h.setAttribute('role', 'button');
    const set = (off: boolean) => {
      section.classList.toggle('collapsed', off);
      h.setAttribute('aria-expanded', String(!off));
      if (off) collapsed.add(title);
      else collapsed.delete(title);
      save();
    };
    set(collapsed.has(title));
    const toggle = () => set(!section.classList.contains('collapsed'));
    h.addEventListener('click', toggle);
    h.addEventListener('keydown', (e) => {
      if (e.key === 'Enter' || e.key === ' ') {
        e.preventDefault();
        toggle();
      }
    });
  };
  root.querySelectorAll(':scope > section').forEach((s) => wire(s as HTMLElement));
  new MutationObserver((records) => {
    for (const r of records) r.addedNodes.forEach((n) => n instanceof HTMLElement && n.tagName === 'SECTION' && wire(n));
  }).observe(root, { childList: true });
}
