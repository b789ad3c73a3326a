import { describe, expect, it } from 'vitest';
import type { AgentAnnouncement, AgentState } from '@cam/protocol';
import { AgentStore, type StoreEvent } from '../src/store';

const state = (id: string, seq: number, x = 0): AgentState => ({ id, seq, t: seq * 0.1, position: [x, 0, 50], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' });
const ann = (id: string, ownerId: string, ownerKind: AgentAnnouncement['ownerKind'] = 'tab'): AgentAnnouncement => ({ id, type: 'vtol', ownerId, ownerKind, name: id, state: state(id, 0) });

describe('AgentStore', () => {
  it('tells own agents from everyone else’s', () => {
    const store = new AgentStore('tab-me');
    expect(store.announce(ann('a', 'tab-me'), 1, 0).owned).toBe(true);
    expect(store.announce(ann('b', 'tab-other'), 1, 0).owned).toBe(false);
  });

  it('applies newer states, ignores unknown ids and stale duplicates', () => {
    const store = new AgentStore('tab-me');
    store.announce(ann('b', 'tab-other'), 1, 0);
    expect(store.applyState(state('nobody', 1), 0)).toBeUndefined();
    store.applyState(state('b', 5, 50), 100);
    store.applyState(state('b', 4, 40), 110);
    expect(store.get('b')!.state.position[0]).toBe(50);
  });

  it('changes owners by epoch and ignores an older change arriving late', () => {
    const store = new AgentStore('tab-me');
    const events: StoreEvent[] = [];
    store.on((e) => events.push(e));
    store.announce(ann('a', 'tab-other'), 1, 0);
    store.setOwner('a', 'worker-1', 'worker', 3, 'owner-left');
    store.setOwner('a', 'tab-other', 'tab', 2, 'late');
    const r = store.get('a')!;
    expect([r.ownerId, r.ownerKind, r.epoch, r.owned]).toEqual(['worker-1', 'worker', 3, false]);
    store.setOwner('a', 'tab-me', 'tab', 4, 'reclaimed');
    expect(store.get('a')!.owned).toBe(true);
    expect(events.filter((e) => e.kind === 'owner')).toHaveLength(2);
  });

  it('drops remote agents before a snapshot, keeping own and local ones', () => {
    const store = new AgentStore('tab-me');
    store.announce(ann('mine', 'tab-me'), 1, 0);
    store.announce(ann('theirs', 'tab-other'), 1, 0);
    store.announce(ann('synthetic', 'bench', 'external'), 1, 0).local = true;
    const before = store.membership;
    const dropped = store.clearRemote((r) => r.owned || r.local === true);
    expect(dropped.map((r) => r.id)).toEqual(['theirs']);
    expect(store.get('mine')).toBeDefined();
    expect(store.get('synthetic')).toBeDefined();
    expect(store.membership).toBeGreaterThan(before);
  });
});

describe('compact frames into the store', () => {
  it('write a remote agent\'s state and track in place: no new state object per frame', async () => {
    const { encodeStateFrame } = await import('@cam/protocol');
    const { StateFrames } = await import('@cam/client');
    const store = new AgentStore('me');
    const a = { id: 'r-1', type: 'quadrotor' as const, ownerId: 'other', ownerKind: 'tab' as const, name: 'R1', handle: 5, state: { id: 'r-1', seq: 0, t: 0, position: [0, 0, 0] as [number, number, number], velocity: [0, 0, 0] as [number, number, number], attitude: [0, 0, 0] as [number, number, number], mode: 'hold' as const } };
    store.announce(a, 1, 0);
    const frames = new StateFrames();
    frames.announced(a);
    let first: object | undefined;
    for (let seq = 1; seq <= 20; seq++) {
      const bytes = encodeStateFrame([{ ...a.state, seq, t: seq * 0.1, position: [seq, 2 * seq, 50], mode: 'waypoint' }], () => 5, 1, 0);
      const f = frames.decode(bytes)!;
      const r = store.applyFrameState(f, 0, seq * 100)!;
      first ??= r.state;
      expect(r.state).toBe(first);
      expect(r.state.position).toEqual([seq, 2 * seq, 50]);
      expect(r.mode).toBe('waypoint');
      expect(r.track.latest()?.p).toEqual([seq, 2 * seq, 50]);
    }
    expect(a.state.position).toEqual([0, 0, 0]); // the announcement's state is left alone
    expect(store.get('r-1')!.track.size).toBeLessThanOrEqual(8);
  });

  it('hands each touched record to the drawer once, with when it last took in a state; never a removed one', () => {
    const store = new AgentStore('tab-me');
    store.announce(ann('a', 'tab-other'), 1, 10);
    store.announce(ann('b', 'tab-other'), 1, 10);
    store.announce(ann('c', 'tab-other'), 1, 10);
    const drained = () => {
      const ids: string[] = [];
      store.drainTouched((r) => ids.push(r.id));
      return ids.sort();
    };
    expect(drained()).toEqual(['a', 'b', 'c']);
    expect(drained()).toEqual([]);
    store.applyState(state('a', 1), 100);
    store.applyState(state('a', 2), 200);
    store.applyState(state('b', 1), 150);
    store.remove('b', 'gone');
    store.setOwner('c', 'worker-1', 'worker', 2, 'owner-left');
    expect(drained()).toEqual(['a', 'c']);
    expect(store.get('a')!.receivedAt).toBe(200);
    store.applyState(state('a', 1), 300); // a stale duplicate is not news
    expect(drained()).toEqual([]);
    expect(store.get('a')!.receivedAt).toBe(200);
  });
});
