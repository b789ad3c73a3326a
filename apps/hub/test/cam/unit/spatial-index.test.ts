// The spatial index alone: states kept by handle past its first capacity, cells followed, the far
// slot, and the numbers it gives senders (which stay bounded however many connections ever sent).
import { describe, expect, it } from 'vitest';
import { REGION_CELL_M, type AgentState } from '@cam/protocol';
import { AgentHandles } from '../../../src/cam/handles';
import { SpatialIndex, cellOf } from '../../../src/cam/spatial-index';

function at(id: string, seq: number, x: number): AgentState {
  return { id, seq, t: seq, position: [x, 10, 50], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
}

describe('SpatialIndex', () => {
  it('keeps the newest state, sender and cell of each agent by handle, past its first capacity', () => {
    const index = new SpatialIndex(new AgentHandles(1), 4);
    const states = Array.from({ length: 50 }, (_, i) => at(`a-${i}`, 1, i * 100));
    const handles = new Uint32Array(50);
    const far = new Uint8Array(50);
    expect(index.updateBatch(states, 'pub', 0, handles, far)).toBe(false);
    expect(index.capacity).toBeGreaterThan(50);
    expect([...far].every((f) => f === 1)).toBe(true); // first states go at the far rate too
    for (let i = 0; i < 50; i++) {
      expect(index.states[handles[i]]).toBe(states[i]);
      expect(index.cell[handles[i]]).toBe(cellOf(states[i].position));
      expect(index.columns.t[handles[i]]).toBe(1);
    }
    // An agent twice in one batch is told; its newest state is the last.
    const twice = [at('a-3', 2, 300), at('a-3', 3, REGION_CELL_M * 5)];
    expect(index.updateBatch(twice, 'other', 500, handles, far)).toBe(true);
    expect(index.states[handles[1]]).toBe(twice[1]);
    expect([...far.subarray(0, 2)]).toEqual([0, 0]); // the same far slot (1 s)
    const out: number[] = [];
    index.handlesIn(cellOf(twice[1].position), 'pub', out);
    expect(out).toEqual([handles[1]]);
    index.handlesIn(cellOf(twice[1].position), 'other', (out.length = 0, out));
    expect(out).toEqual([]); // its newest state is other's own
    index.remove('a-3');
    expect(index.has(handles[1])).toBe(false);
    expect(index.size).toBe(49);
  });

  it('keeps its sender numbers bounded while ever new connections publish and none is dropped (other processes\' senders)', () => {
    const index = new SpatialIndex(new AgentHandles(1));
    const handles = new Uint32Array(1);
    const far = new Uint8Array(1);
    for (let k = 0; k < 20_000; k++) index.updateBatch([at(`agent-${k % 10}`, k, 0)], `remote-${k}`, k, handles, far);
    const inside = index as unknown as { senderNumbers: Map<string, number> };
    expect(inside.senderNumbers.size).toBeLessThanOrEqual(2_048);
    // The newest senders are still known and still told apart.
    const mine: number[] = [];
    index.handlesIn(cellOf([0, 10, 50]), 'remote-19999', mine);
    expect(mine).toHaveLength(9);
  });
});
