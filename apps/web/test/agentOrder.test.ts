import { describe, expect, it } from 'vitest';
import type { AgentRecord } from '../src/store';
import { AgentOrder } from '../src/ui/agentOrder';

// The agent list's order: numeric collation, both directions, reuse while nothing it sorts by changed.

const rec = (name: string, speed = 0, mode = 'hold'): AgentRecord =>
  ({ id: name, name, type: 'vtol', mode, ownerId: 'o', state: { velocity: [speed, 0, 0] } }) as unknown as AgentRecord;

describe('AgentOrder', () => {
  it('sorts names with numbers in numeric order, in both directions', () => {
    const order = new AgentOrder((r, key) => (key === 'mode' ? r.mode : r.name));
    const records = ['VTOL 10', 'VTOL 2', 'Quad 1', 'VTOL 1'].map((n) => rec(n));
    expect(order.order(records, 'name', 1, 'm1').map((r) => r.name)).toEqual(['Quad 1', 'VTOL 1', 'VTOL 2', 'VTOL 10']);
    expect(order.order(records, 'name', -1, 'm1').map((r) => r.name)).toEqual(['VTOL 10', 'VTOL 2', 'VTOL 1', 'Quad 1']);
  });

  it('reuses an order by name while the stamp is the same, and sorts again when it changes or is empty', () => {
    let calls = 0;
    const order = new AgentOrder((r) => (calls++, r.name));
    const records = Array.from({ length: 50 }, (_, i) => rec(`a${49 - i}`));
    const first = order.order(records, 'name', 1, 'm1');
    const made = calls;
    expect(order.order(records, 'name', 1, 'm1')).toBe(first);
    expect(calls).toBe(made); // not a single key computed again
    expect(order.order(records, 'name', 1, 'm2')).not.toBe(first);
    expect(order.order(records, 'name', 1, '')).not.toBe(order.order(records, 'name', 1, ''));
    expect(first[0].name).toBe('a0');
  });

  it('sorts by speed every time (speeds change without the membership)', () => {
    const order = new AgentOrder((r) => r.name);
    const records = [rec('a', 5), rec('b', 1), rec('c', 3)];
    expect(order.order(records, 'speed', 1, 'm1').map((r) => r.name)).toEqual(['b', 'c', 'a']);
    records[0].state.velocity[0] = 0;
    expect(order.order(records, 'speed', 1, 'm1').map((r) => r.name)).toEqual(['a', 'b', 'c']);
  });
});
