import type { AgentRecord } from '../store';
import { speedOf } from './agentOrder';

// The agent list's rows, updated in place. Rebuilding up to 300 rows (5 cells each) on nearly
// every refresh of a world with moving agents made the browser restyle and lay out the whole
// table each time, inside the next animation frame. Here a pool of row elements is reused by
// position and a cell is written only when what it shows differs from what it should show, so a
// refresh where one speed changed writes one text node.

/** What one row shows: the texts of its five cells and the row's flags. */
export interface AgentRowView {
  id: string;
  name: string;
  /** 'VTOL' or 'quad'. */
  type: string;
  owner: string;
  mode: string;
  /** m/s, one decimal. */
  speed: string;
  selected: boolean;
  own: boolean;
}

/** How the list names an agent's owner (also what the owner column sorts and filters by). */
export function ownerLabel(r: AgentRecord): string {
  if (r.owned) return 'this tab';
  switch (r.ownerKind) {
    case 'tab':
      return `tab ${r.ownerId}`;
    case 'worker':
      return `worker ${r.ownerId}`;
    case 'service':
      return `service ${r.ownerId}`;
    default:
      return `${r.ownerKind} ${r.ownerId}`;
  }
}

export function rowView(r: AgentRecord, selected: boolean): AgentRowView {
  return { id: r.id, name: r.name, type: r.type === 'vtol' ? 'VTOL' : 'quad', owner: ownerLabel(r), mode: r.mode, speed: speedOf(r).toFixed(1), selected, own: r.owned };
}

/** The filter box's words, lower case; none when it is blank. */
export function filterWords(text: string): string[] {
  return text.trim().toLowerCase().split(/\s+/).filter(Boolean);
}

/** True when every word occurs in the agent's name, id, owner, type or mode. */
export function matchesFilter(r: AgentRecord, words: readonly string[]): boolean {
  if (words.length === 0) return true;
  const text = `${r.name} ${r.id} ${ownerLabel(r)} ${r.type} ${r.mode}`.toLowerCase();
  return words.every((w) => text.includes(w));
}

/** The row's class attribute, as the list has always written it. */
function rowClass(v: AgentRowView): string {
  return `${v.selected ? 'selected' : ''} ${v.own ? 'own' : ''}`;
}

/** A pooled row and what each of its attributes and cells was last written with. */
interface PooledRow {
  readonly tr: HTMLTableRowElement;
  readonly cells: HTMLTableCellElement[];
  /** null before the first write, so a new row gets everything written once. */
  id: string | null;
  cls: string | null;
  /** The five cell texts; the name cell's title is the id, the owner cell's the owner. */
  texts: (string | null)[];
}

const CELLS = 5;

export class AgentRows {
  private readonly pool: PooledRow[] = [];
  /** How many pooled rows are in the body now: always the first ones, in order. */
  private attached = 0;

  /**
   * @param body the table body the rows live in (nothing else may add rows to it)
   * @param max rows shown at most; views beyond are left out
   */
  constructor(
    readonly body: HTMLTableSectionElement,
    readonly max = 300,
    private readonly doc: Pick<Document, 'createElement'> = document,
  ) {}

  /** Shows `views` in this order: row i shows views[i]; rows beyond are taken out of the body (kept for later). */
  show(views: readonly AgentRowView[]): void {
    const n = Math.min(views.length, this.max);
    while (this.pool.length < n) this.pool.push(this.make());
    for (let i = 0; i < n; i++) this.write(this.pool[i], views[i]);
    if (n > this.attached) this.body.append(...this.pool.slice(this.attached, n).map((p) => p.tr));
    for (let i = this.attached - 1; i >= n; i--) this.pool[i].tr.remove();
    this.attached = n;
  }

  /** The row elements shown now, in order (tests, and whoever needs a row by position). */
  rows(): HTMLTableRowElement[] {
    return this.pool.slice(0, this.attached).map((p) => p.tr);
  }

  private make(): PooledRow {
    const tr = this.doc.createElement('tr');
    const cells: HTMLTableCellElement[] = [];
    for (let c = 0; c < CELLS; c++) {
      const td = this.doc.createElement('td');
      if (c === 2) td.setAttribute('class', 'owner');
      cells.push(td);
      tr.append(td);
    }
    return { tr, cells, id: null, cls: null, texts: [null, null, null, null, null] };
  }

  private write(p: PooledRow, v: AgentRowView): void {
    if (p.id !== v.id) {
      p.id = v.id;
      p.tr.setAttribute('data-id', v.id);
      p.cells[0].setAttribute('title', v.id);
    }
    const cls = rowClass(v);
    if (p.cls !== cls) {
      p.cls = cls;
      p.tr.setAttribute('class', cls);
    }
    this.text(p, 0, v.name);
    this.text(p, 1, v.type);
    if (this.text(p, 2, v.owner)) p.cells[2].setAttribute('title', v.owner);
    this.text(p, 3, v.mode);
    this.text(p, 4, v.speed);
  }

  /** Writes cell c's text when it differs; true when it did. */
  private text(p: PooledRow, c: number, value: string): boolean {
    if (p.texts[c] === value) return false;
    p.texts[c] = value;
    p.cells[c].textContent = value;
    return true;
  }
}
