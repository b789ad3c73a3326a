// Region delivery and the whole-world compact path of LocalFanout, over a HubContext that records
// sends (no SignalR server): what a region subscriber's messages hold after the agents changed
// between a state's arrival and the flush (removed, re-published by the subscriber itself, moved
// away), that a flushed state is not sent again, the message size limit, many more agents than the
// columns first hold, a subscriber whose receipts are held, and frames that hold exactly the states.
import { describe, expect, it } from 'vitest';
import { rng } from '@cam/testing';
import { NO_EPOCH, REGION_CELL_M, StateFrameDecoder, type AgentState, type Region, type Subscription } from '@cam/protocol';
import { CamMetrics } from '../../../src/metrics';
import { ManualClock } from '../../../src/signalr/clock';
import { LocalFanout } from '../../../src/cam/local-fanout';
import { FLUSH_MS } from '../../../src/cam/region-delivery';
import { RecordingHub } from './support/recording-hub';
import { announcement } from './support/samples';

const BOX: Region = { kind: 'box', min: [0, 0, 0], max: [4_000, 4_000, 400] };
const COMPACT: Subscription = { topics: ['AgentState'], encoding: 'compact', region: BOX };

function setup() {
  const hub = new RecordingHub();
  const clock = new ManualClock();
  const fanout = new LocalFanout(() => hub.context, new CamMetrics({ defaultMetrics: false }), { clock });
  return { hub, clock, fanout };
}

function at(id: string, seq: number, position: [number, number, number], extra: Partial<AgentState> = {}): AgentState {
  return { id, seq, t: seq * 0.1, position, velocity: [1.5, -2, 0.25], attitude: [0.01, 0.02, 1.5], mode: 'waypoint', ...extra };
}

interface Decoded {
  id: string;
  seq: number;
  t: number;
  position: number[];
  velocity: number[];
  attitude: number[];
  mode: string;
  epoch: number;
}

/** Every state of every AgentStateFrame a connection got, decoded, in order, with message sizes. */
function frames(hub: RecordingHub, connectionId: string, fanout: LocalFanout, ids: readonly string[]): { states: Decoded[]; sizes: number[] } {
  const byHandle = new Map(ids.map((id) => [fanout.handles.peek(id), id]));
  const d = new StateFrameDecoder();
  const states: Decoded[] = [];
  const sizes: number[] = [];
  for (const { frame } of hub.of<{ frame: Uint8Array }>(connectionId, 'AgentStateFrame')) {
    const n = d.decode(frame);
    sizes.push(n);
    expect(d.handleSpace).toBe(fanout.handles.space);
    for (let i = 0; i < n; i++) {
      const id = byHandle.get(d.handle[i]);
      expect(id, `handle ${d.handle[i]}`).toBeDefined();
      const v = (a: Float32Array) => [a[3 * i], a[3 * i + 1], a[3 * i + 2]];
      states.push({ id: id!, seq: d.seq[i], t: d.t[i], position: v(d.position), velocity: v(d.velocity), attitude: v(d.attitude), mode: d.modeOf(i), epoch: d.epoch[i] });
    }
  }
  return { states, sizes };
}

/** A state as a frame carries it (float32 vectors, no epoch as NO_EPOCH). */
function asFramed(s: AgentState): Decoded {
  const f = (v: readonly number[]) => v.map((x) => Math.fround(x));
  return { id: s.id, seq: s.seq, t: s.t, position: f(s.position), velocity: f(s.velocity), attitude: f(s.attitude), mode: s.mode, epoch: s.epoch ?? NO_EPOCH };
}

describe('region delivery', () => {
  it('sends each state once, as the frame encodes it, and nothing more once it has left', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('sub', COMPACT);
    const r = rng(3);
    const sent = Array.from({ length: 40 }, (_, i) =>
      at(`a-${i}`, 1 + i, [r() * 4_000, r() * 4_000, r() * 400], { mode: (['hold', 'convoy', 'land'] as const)[i % 3], ...(i % 2 ? { epoch: i } : {}) }),
    );
    fanout.publishStates(sent, 'pub');
    clock.advance(FLUSH_MS);
    const got = frames(hub, 'sub', fanout, sent.map((s) => s.id));
    expect(got.states).toEqual(sent.map(asFramed));
    hub.clear();
    clock.advance(FLUSH_MS * 5);
    expect(hub.of('sub', 'AgentStateFrame')).toHaveLength(0);
    // A newer state of one agent: only that one goes.
    fanout.publishStates([{ ...sent[7], seq: 100 }], 'pub');
    clock.advance(FLUSH_MS);
    expect(frames(hub, 'sub', fanout, sent.map((s) => s.id)).states.map((s) => [s.id, s.seq])).toEqual([['a-7', 100]]);
  });

  it('sends nothing of an agent removed before the flush, nor of one whose newest state is the subscriber\'s own', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('sub', COMPACT);
    fanout.publishStates([at('gone', 1, [100, 100, 50]), at('mine', 1, [200, 200, 50]), at('kept', 1, [300, 300, 50])], 'pub');
    fanout.publishEvent('AgentRemoved', { id: 'gone', reason: 'removed', by: 'pub' });
    // The subscriber took 'mine' over and published it since.
    fanout.publishStates([at('mine', 2, [210, 200, 50])], 'sub');
    clock.advance(FLUSH_MS);
    expect(frames(hub, 'sub', fanout, ['gone', 'mine', 'kept']).states.map((s) => s.id)).toEqual(['kept']);
    // Announced again (same id, same handle): its old pending state stays unsent, its new states go.
    hub.clear();
    fanout.publishEvent('AgentAnnouncement', announcement('gone', 'pub'));
    clock.advance(FLUSH_MS);
    expect(frames(hub, 'sub', fanout, ['gone']).states).toHaveLength(0);
    fanout.publishStates([at('gone', 5, [100, 100, 50])], 'pub');
    clock.advance(FLUSH_MS);
    expect(frames(hub, 'sub', fanout, ['gone']).states.map((s) => s.seq)).toEqual([5]);
  });

  it('never sends a state from beyond the region margin, even of an agent that was pending inside it', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('sub', COMPACT);
    fanout.publishStates([at('runner', 1, [2_000, 2_000, 100])], 'pub');
    fanout.publishStates([at('runner', 2, [30_000, 2_000, 100])], 'pub');
    clock.advance(FLUSH_MS);
    for (const s of frames(hub, 'sub', fanout, ['runner']).states) expect(s.position[0]).toBeLessThanOrEqual(4_000 + REGION_CELL_M);
  });

  it('splits a large pending set into messages of at most 5,000 states, far past the columns\' first capacity', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('sub', COMPACT);
    const json = 'json';
    fanout.subscribe(json, { topics: ['AgentState'], batched: true, region: BOX });
    const r = rng(8);
    const ids = Array.from({ length: 12_345 }, (_, i) => `n-${i}`);
    const states = ids.map((id, i) => at(id, 1, [r() * 4_000, r() * 4_000, r() * 400], { t: i }));
    for (let i = 0; i < states.length; i += 1_000) fanout.publishStates(states.slice(i, i + 1_000), 'pub');
    clock.advance(FLUSH_MS);
    clock.advance(FLUSH_MS);
    clock.advance(FLUSH_MS);
    expect(fanout.index.capacity).toBeGreaterThan(12_345);
    const got = frames(hub, 'sub', fanout, ids);
    expect(got.sizes).toEqual([5_000, 5_000, 2_345]);
    // (as text: a deep comparison of 12,345 objects is slow)
    expect(JSON.stringify(got.states)).toBe(JSON.stringify(states.map(asFramed)));
    // The JSON form carries the very objects published.
    const batches = hub.of<{ states: AgentState[] }>(json, 'AgentStateBatch');
    expect(batches.map((b) => b.states.length)).toEqual([5_000, 5_000, 2_345]);
    const flat = batches.flatMap((b) => b.states);
    expect(flat.length).toBe(states.length);
    expect(flat.every((s, i) => s === states[i])).toBe(true);
  });

  it('keeps only the newest state of each agent while the previous message has not left', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('slow', COMPACT);
    const ids = ['s-0', 's-1', 's-2'];
    const round = (seq: number) => fanout.publishStates(ids.map((id, i) => at(id, seq, [500 + i * 1_000, 500, 100])), 'pub');
    hub.block('slow');
    round(1);
    clock.advance(FLUSH_MS);
    for (let seq = 2; seq <= 20; seq++) {
      round(seq);
      clock.advance(FLUSH_MS);
    }
    expect(hub.of('slow', 'AgentStateFrame')).toHaveLength(1);
    hub.release('slow');
    clock.advance(FLUSH_MS);
    const got = frames(hub, 'slow', fanout, ids);
    expect(got.sizes).toEqual([3, 3]);
    expect(got.states.slice(3).map((s) => [s.id, s.seq])).toEqual(ids.map((id) => [id, 20]));
  });

  it('sends an agent brought into view by UpdateRegion once, with its latest state, not again from its pending mark', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('sub', { topics: ['AgentState'], encoding: 'compact', region: { kind: 'box', min: [0, 0, 0], max: [1_500, 1_500, 400] } });
    fanout.publishStates([at('edge', 1, [2_200, 500, 100]), at('far', 1, [9_500, 500, 100])], 'pub');
    // 'edge' is pending (its cell is in the margin); the region grows before the flush.
    fanout.updateRegion('sub', { kind: 'box', min: [0, 0, 0], max: [10_000, 1_500, 400] });
    clock.advance(FLUSH_MS);
    const got = frames(hub, 'sub', fanout, ['edge', 'far']).states.map((s) => [s.id, s.seq]);
    expect(got.filter(([id]) => id === 'far')).toEqual([['far', 1]]);
    expect(got.filter(([id]) => id === 'edge').length).toBeLessThanOrEqual(1);
  });

  it('stays exact and bounded while agents are removed and announced again over and over behind a held receipt', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('slow', COMPACT);
    const ids = Array.from({ length: 20 }, (_, i) => `c-${i}`);
    hub.block('slow');
    fanout.publishStates([at('first', 1, [100, 100, 100])], 'pub');
    clock.advance(FLUSH_MS);
    let seq = 1;
    for (let k = 0; k < 500; k++) {
      const id = ids[k % ids.length];
      fanout.publishStates([at(id, ++seq, [100 + k, 200, 100])], 'pub');
      fanout.publishEvent('AgentRemoved', { id, reason: 'removed', by: 'pub' });
      fanout.publishEvent('AgentAnnouncement', announcement(id, 'pub'));
      fanout.publishStates([at(id, ++seq, [100 + k, 300, 100])], 'pub');
      clock.advance(1);
    }
    hub.release('slow');
    clock.advance(FLUSH_MS);
    const got = frames(hub, 'slow', fanout, ['first', ...ids]);
    expect(got.sizes).toEqual([1, 20]);
    // Each agent once, with the state published after its last announcement.
    const newest = new Map<string, number>();
    for (let k = 0; k < 500; k++) newest.set(ids[k % ids.length], 3 + 2 * k);
    expect(new Map(got.states.slice(1).map((s) => [s.id, s.seq]))).toEqual(newest);
    // 1,000 marks and 500 cleared ones went through the pending list: it never grew past its first size.
    const inside = fanout as unknown as { regions: { subscribers: Map<string, { list: Uint32Array }> } };
    expect(inside.regions.subscribers.get('slow')!.list.length).toBe(64);
  });

  it('keeps the sender out, and marks of a subscriber that left are dropped', () => {
    const { hub, clock, fanout } = setup();
    fanout.subscribe('a', COMPACT);
    fanout.subscribe('b', COMPACT);
    fanout.publishStates([at('x', 1, [100, 100, 100])], 'a');
    fanout.dropConnection('b');
    clock.advance(FLUSH_MS);
    expect(hub.of('a', 'AgentStateFrame')).toHaveLength(0);
    expect(hub.of('b', 'AgentStateFrame')).toHaveLength(0);
    fanout.subscribe('b', COMPACT);
    fanout.publishStates([at('x', 2, [100, 100, 100])], 'a');
    clock.advance(FLUSH_MS);
    expect(frames(hub, 'b', fanout, ['x']).states.map((s) => s.seq)).toEqual([2]);
  });
});

describe('whole-world compact subscribers', () => {
  it('get one frame per batch with exactly its states, an agent twice in a batch included, never their own', async () => {
    const { hub, fanout } = setup();
    fanout.subscribe('world', { topics: ['AgentState'], encoding: 'compact' });
    fanout.subscribe('pub', { topics: ['AgentState'], encoding: 'compact' });
    await Promise.resolve();
    const batch = [at('w-0', 1, [10, 20, 30]), at('w-1', 1, [-5_000, 7_000, 300], { epoch: 3 }), at('w-0', 2, [11, 20, 30])];
    fanout.publishStates(batch, 'pub');
    fanout.publishStates([at('w-1', 2, [-5_000, 7_001, 300])], 'pub');
    const got = frames(hub, 'world', fanout, ['w-0', 'w-1']);
    expect(got.sizes).toEqual([3, 1]);
    expect(got.states).toEqual([...batch, at('w-1', 2, [-5_000, 7_001, 300])].map(asFramed));
    expect(hub.of('pub', 'AgentStateFrame')).toHaveLength(0);
  });
});
