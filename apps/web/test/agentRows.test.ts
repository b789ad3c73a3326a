import { beforeEach, describe, expect, it } from 'vitest';
import type { AgentRecord } from '../src/store';
import { AgentOrder, type SortKey } from '../src/ui/agentOrder';
import { AgentRows, filterWords, matchesFilter, ownerLabel, rowView, type AgentRowView } from '../src/ui/agentRows';

// The agent list's rows are updated in place: the same elements before and after a refresh, and
// only the attributes and cell texts that changed are written. The tests run without a browser:
// a minimal element that records every write stands in for the DOM (AgentRows only creates
// elements, sets attributes and texts, appends and removes).

let writes: string[] = [];

class FakeElement {
  readonly attributes = new Map<string, string>();
  readonly children: FakeElement[] = [];
  parent: FakeElement | undefined;
  private text = '';

  constructor(readonly tag: string) {}

  get textContent(): string {
    return this.text;
  }

  set textContent(v: string) {
    writes.push(`${this.tag} text=${v}`);
    this.text = v;
  }

  setAttribute(name: string, value: string): void {
    writes.push(`${this.tag} ${name}=${value}`);
    this.attributes.set(name, value);
  }

  getAttribute(name: string): string | null {
    return this.attributes.get(name) ?? null;
  }

  append(...nodes: FakeElement[]): void {
    for (const n of nodes) {
      n.remove();
      n.parent = this;
      this.children.push(n);
    }
  }

  remove(): void {
    if (!this.parent) return;
    this.parent.children.splice(this.parent.children.indexOf(this), 1);
    this.parent = undefined;
  }
}

const fakeDocument = { createElement: (tag: string) => new FakeElement(tag) } as unknown as Pick<Document, 'createElement'>;

function table(max = 300): { body: FakeElement; rows: AgentRows } {
  const body = new FakeElement('tbody');
  return { body, rows: new AgentRows(body as unknown as HTMLTableSectionElement, max, fakeDocument) };
}

const ids = (body: FakeElement) => body.children.map((tr) => tr.getAttribute('data-id'));
const cellTexts = (tr: FakeElement) => tr.children.map((td) => td.textContent);

const view = (id: string, over: Partial<AgentRowView> = {}): AgentRowView => ({
  id,
  name: `name ${id}`,
  type: 'VTOL',
  owner: 'tab tab-1',
  mode: 'hold',
  speed: '0.0',
  selected: false,
  own: false,
  ...over,
});

function rec(id: string, name: string, speed: number, over: Partial<AgentRecord> = {}): AgentRecord {
  return { id, name, type: 'vtol', mode: 'hold', ownerId: 'tab-1', ownerKind: 'tab', owned: false, state: { velocity: [speed, 0, 0] }, ...over } as unknown as AgentRecord;
}

beforeEach(() => {
  writes = [];
});

describe('AgentRows', () => {
  it('writes every attribute and cell of a new row once, as the list always showed them', () => {
    const { body, rows } = table();
    rows.show([view('a.q1', { selected: true, own: true, owner: 'this tab', speed: '3.5' })]);
    expect(body.children).toHaveLength(1);
    const tr = body.children[0];
    expect(tr.tag).toBe('tr');
    expect(tr.getAttribute('data-id')).toBe('a.q1');
    expect(tr.getAttribute('class')).toBe('selected own');
    expect(cellTexts(tr)).toEqual(['name a.q1', 'VTOL', 'this tab', 'hold', '3.5']);
    expect(tr.children[0].getAttribute('title')).toBe('a.q1');
    expect(tr.children[2].getAttribute('class')).toBe('owner');
    expect(tr.children[2].getAttribute('title')).toBe('this tab');
    rows.show([view('b.v1')]);
    expect(body.children[0]).toBe(tr);
    expect(tr.getAttribute('class')).toBe(' ');
  });

  it('keeps the same row elements when only a speed changed, and writes that one cell alone', () => {
    const { body, rows } = table();
    const views = ['a', 'b', 'c'].map((id) => view(id, { speed: '10.0' }));
    rows.show(views);
    const before = rows.rows();
    const cellsBefore = before.map((tr) => [...(tr as unknown as FakeElement).children]);
    writes = [];

    views[1] = { ...views[1], speed: '12.3' };
    rows.show(views);

    expect(rows.rows()).toHaveLength(3);
    rows.rows().forEach((tr, i) => expect(tr).toBe(before[i]));
    body.children.forEach((tr, i) => {
      expect(tr).toBe(before[i]);
      tr.children.forEach((td, c) => expect(td).toBe(cellsBefore[i][c]));
    });
    expect(writes).toEqual(['td text=12.3']);
    expect(cellTexts(body.children[1])[4]).toBe('12.3');
  });

  it('writes nothing when nothing changed, and only what changed otherwise', () => {
    const { body, rows } = table();
    const views = [view('a'), view('b')];
    rows.show(views);
    writes = [];
    rows.show(views.map((v) => ({ ...v })));
    expect(writes).toEqual([]);

    rows.show([{ ...views[0], selected: true }, views[1]]);
    expect(writes).toEqual(['tr class=selected ']);
    writes = [];
    rows.show([{ ...views[0], selected: true }, { ...views[1], owner: 'worker w-1', mode: 'waypoint' }]);
    expect(writes).toEqual(['td text=worker w-1', 'td title=worker w-1', 'td text=waypoint']);
    expect(body.children[1].children[2].getAttribute('title')).toBe('worker w-1');
  });

  it('moves agents between rows by position: a row takes the id, title and texts of its new agent', () => {
    const { body, rows } = table();
    rows.show([view('a'), view('b')]);
    const [first, second] = rows.rows();
    writes = [];
    rows.show([view('b'), view('a')]);
    expect(rows.rows()[0]).toBe(first);
    expect(rows.rows()[1]).toBe(second);
    expect(ids(body)).toEqual(['b', 'a']);
    expect((first as unknown as FakeElement).children[0].getAttribute('title')).toBe('b');
    // Per row: data-id, the name cell's title and its text; type, owner, mode and speed are the same.
    expect(writes).toEqual(['tr data-id=b', 'td title=b', 'td text=name b', 'tr data-id=a', 'td title=a', 'td text=name a']);
  });

  it('takes surplus rows out of the body and brings the same ones back, never more than max', () => {
    const { body, rows } = table(3);
    rows.show(['a', 'b', 'c', 'd', 'e'].map((id) => view(id)));
    expect(ids(body)).toEqual(['a', 'b', 'c']);
    const pooled = rows.rows();
    rows.show([view('c')]);
    expect(ids(body)).toEqual(['c']);
    expect(body.children[0]).toBe(pooled[0]);
    expect((pooled[1] as unknown as FakeElement).parent).toBeUndefined();
    rows.show([]);
    expect(body.children).toHaveLength(0);
    writes = [];
    rows.show([view('c'), view('b'), view('a')]);
    expect(ids(body)).toEqual(['c', 'b', 'a']);
    body.children.forEach((tr, i) => expect(tr).toBe(pooled[i]));
    // Row 0 still shows c and row 1 b from before: only row 2 (it showed c) is rewritten.
    expect(writes).toEqual(['tr data-id=a', 'td title=a', 'td text=name a']);
  });
});

describe('the agent list pipeline: filter, order, rows', () => {
  const records = [
    rec('t1.v2', 'VTOL 2', 4),
    rec('t1.v10', 'VTOL 10', 1),
    rec('me.q1', 'Quad 1', 9, { type: 'quadrotor', owned: true, ownerId: 'me', mode: 'waypoint' }),
    rec('w.v1', 'VTOL 1', 2, { ownerKind: 'worker', ownerId: 'w-7' }),
  ];
  const order = new AgentOrder((r, key) => (key === 'owner' ? ownerLabel(r) : key === 'type' ? r.type : key === 'mode' ? r.mode : r.name));
  const showList = (filter: string, key: SortKey, dir: number, rows: AgentRows, onlyMine = false) => {
    const words = filterWords(filter);
    const filtered = records.filter((r) => (!onlyMine || r.owned) && matchesFilter(r, words));
    rows.show(order.order(filtered, key, dir, '').map((r) => rowView(r, false)));
  };

  it('shows the right rows in the right order after the sort and the filter change, on the same elements', () => {
    const { body, rows } = table();
    showList('', 'name', 1, rows);
    expect(ids(body)).toEqual(['me.q1', 'w.v1', 't1.v2', 't1.v10']);
    const pooled = rows.rows();
    expect(cellTexts(body.children[0])).toEqual(['Quad 1', 'quad', 'this tab', 'waypoint', '9.0']);
    expect(cellTexts(body.children[1])[2]).toBe('worker w-7');

    showList('', 'name', -1, rows);
    expect(ids(body)).toEqual(['t1.v10', 't1.v2', 'w.v1', 'me.q1']);
    expect(cellTexts(body.children[3])).toEqual(['Quad 1', 'quad', 'this tab', 'waypoint', '9.0']);

    showList('', 'speed', 1, rows);
    expect(ids(body)).toEqual(['t1.v10', 'w.v1', 't1.v2', 'me.q1']);
    expect(body.children.map((tr) => cellTexts(tr)[4])).toEqual(['1.0', '2.0', '4.0', '9.0']);

    showList('vtol tab', 'name', 1, rows);
    expect(ids(body)).toEqual(['t1.v2', 't1.v10']);
    showList('WORKER', 'name', 1, rows);
    expect(ids(body)).toEqual(['w.v1']);
    showList('', 'owner', 1, rows, true);
    expect(ids(body)).toEqual(['me.q1']);
    expect(body.children[0].getAttribute('class')).toBe(' own');
    showList('nothing-matches', 'name', 1, rows);
    expect(body.children).toHaveLength(0);

    showList('  ', 'name', 1, rows);
    expect(ids(body)).toEqual(['me.q1', 'w.v1', 't1.v2', 't1.v10']);
    body.children.forEach((tr, i) => expect(tr).toBe(pooled[i]));
  });

  it('matches every word of the filter against name, id, owner, type and mode, case-insensitively', () => {
    expect(filterWords('  Quad   WAY ')).toEqual(['quad', 'way']);
    expect(filterWords('   ')).toEqual([]);
    const quad = records[2];
    expect(matchesFilter(quad, ['quad', 'way'])).toBe(true);
    expect(matchesFilter(quad, ['this', 'tab'])).toBe(true);
    expect(matchesFilter(quad, ['me.q1'])).toBe(true);
    expect(matchesFilter(quad, ['quad', 'hold'])).toBe(false);
    expect(matchesFilter(records[3], ['w-7'])).toBe(true);
    expect(matchesFilter(records[3], [])).toBe(true);
  });
});
