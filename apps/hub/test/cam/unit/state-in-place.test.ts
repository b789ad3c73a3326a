// The memory store changes a record's state in place (a copy per state was the hub's cost per state);
// what that could break: snapshots that show an older state than the store, a cached entry kept after
// a change of owner or command, records handed out earlier changing under their holder.
import { beforeEach, describe, expect, it } from 'vitest';
import { DEFAULT_WORLD, type AgentState } from '@cam/protocol';
import { MemoryWorldStore } from '../../../src/cam/memory-store';
import { snapshotBuilder } from '../../../src/cam/snapshots';
import { AgentHandles } from '../../../src/cam/handles';
import { DEFAULT_QUOTAS, Quotas } from '../../../src/cam/quotas';
import type { PreEncoded } from '../../../src/signalr/pre-encoded';
import type { OwnerRef } from '../../../src/cam/store';
import { ManualClock } from '../../../src/signalr/clock';
import { announcement, state } from './support/samples';

const tabA: OwnerRef = { ownerId: 'tab-a', ownerKind: 'tab', connectionId: 'c1' };
const tabAAgain: OwnerRef = { ownerId: 'tab-a', ownerKind: 'tab', connectionId: 'c2' };
const worker: OwnerRef = { ownerId: 'w-1', ownerKind: 'worker', connectionId: 'cw' };

interface Entry {
  announcement: { id: string; ownerId: string; handle?: number };
  state: AgentState;
  receivedAt?: number;
  command?: unknown;
  epoch: number;
  handle?: number;
}

/** The agents of a built snapshot: each a PreEncoded entry, by id. */
function entries(snapshot: PreEncoded): Map<string, PreEncoded> {
  const agents = (snapshot.value as { agents: PreEncoded[] }).agents;
  return new Map(agents.map((a) => [(a.value as Entry).announcement.id, a]));
}
const valueOf = (entry: PreEncoded | undefined) => entry!.value as Entry;

describe('memory store: states in place', () => {
  let clock: ManualClock;
  let store: MemoryWorldStore;
  beforeEach(async () => {
    clock = new ManualClock(1_000);
    store = new MemoryWorldStore(DEFAULT_WORLD, clock);
    await store.claimAgent(announcement('a1', 'tab-a'), tabA);
    await store.claimAgent(announcement('a2', 'tab-a'), tabA);
  });

  it('a snapshot after a new state shows it; an unchanged agent keeps its encoded entry (same object)', async () => {
    const build = snapshotBuilder(store, () => clock.now());
    const first = entries(await build());
    clock.advance(100);
    const s1 = state('a1', 1);
    await store.applyStates([s1], tabA);
    const second = entries(await build());
    expect(valueOf(second.get('a1'))).toMatchObject({ state: s1, receivedAt: 1_100, epoch: 1 });
    expect(second.get('a1')).not.toBe(first.get('a1'));
    expect(second.get('a2')).toBe(first.get('a2'));
    // Nothing moved: every entry is the one built before.
    const third = entries(await build());
    expect(third.get('a1')).toBe(second.get('a1'));
    expect(third.get('a2')).toBe(second.get('a2'));
  });

  it('the same state object stored again at a later time is a new entry (the state time changed)', async () => {
    const build = snapshotBuilder(store, () => clock.now());
    const s1 = state('a1', 1);
    await store.applyStates([s1], tabA);
    const first = entries(await build());
    clock.advance(50);
    await store.applyStates([s1], tabA);
    const second = entries(await build());
    expect(second.get('a1')).not.toBe(first.get('a1'));
    expect(valueOf(second.get('a1')).receivedAt).toBe(1_050);
  });

  it('a changed command, owner or home shows in the next snapshot', async () => {
    const build = snapshotBuilder(store, () => clock.now());
    const before = entries(await build());
    await store.setCommand('a1', { kind: 'hold' });
    await store.transferAgent('a2', worker);
    const after = entries(await build());
    expect(valueOf(after.get('a1'))).toMatchObject({ command: { kind: 'hold' }, epoch: 1 });
    expect(valueOf(after.get('a2'))).toMatchObject({ announcement: { ownerId: 'w-1' }, epoch: 2 });
    expect(after.get('a1')).not.toBe(before.get('a1'));
    // A state after the transfer, from the new owner, in the new record.
    const s = state('a2', 9, { epoch: 2 });
    await store.applyStates([s], worker);
    expect(valueOf(entries(await build()).get('a2'))).toMatchObject({ state: s, epoch: 2, announcement: { ownerId: 'w-1' } });
  });

  it('with handles, the entry and its announcement name the handle, before and after a new state', async () => {
    const handles = new AgentHandles(7);
    const build = snapshotBuilder(store, () => clock.now(), handles);
    const first = entries(await build());
    const handle = handles.of('a1');
    expect(valueOf(first.get('a1'))).toMatchObject({ handle, announcement: { id: 'a1', handle } });
    await store.applyStates([state('a1', 3)], tabA);
    const second = entries(await build());
    expect(valueOf(second.get('a1'))).toMatchObject({ handle, announcement: { id: 'a1', handle }, state: { seq: 3 } });
    // The record's own announcement is not given the handle.
    expect((await store.getAgent('a1'))!.announcement).not.toHaveProperty('handle');
  });

  it('a record handed out by removeAgent, a transfer or a re-announce never changes again', async () => {
    await store.applyStates([state('a1', 1), state('a2', 1)], tabA);
    const beforeTransfer = (await store.getAgent('a1'))!;
    const moved = (await store.transferAgent('a1', worker))!;
    clock.advance(10);
    await store.applyStates([state('a1', 2, { epoch: 2 })], worker);
    expect(beforeTransfer).toMatchObject({ ownerId: 'tab-a', epoch: 1, state: { seq: 1 }, stateAt: 1_000 });
    expect(moved.state.seq).toBe(2);

    const removed = await store.removeAgent('a2', tabA);
    if (!removed.ok) throw new Error('unreachable');
    await store.claimAgent(announcement('a2', 'tab-a'), tabA);
    await store.applyStates([state('a2', 5)], tabA);
    expect(removed.record).toMatchObject({ state: { seq: 1 }, stateAt: 1_000 });
    expect((await store.getAgent('a2'))!.state.seq).toBe(5);

    const reclaimed = await store.claimAgent(announcement('a2', 'tab-a'), tabAAgain);
    if (!reclaimed.ok) throw new Error('unreachable');
    await store.applyStates([state('a2', 6, { epoch: 2 })], tabAAgain);
    expect(reclaimed.previous).toMatchObject({ connectionId: 'c1', epoch: 1, state: { seq: 5 } });
    expect(reclaimed.record.state.seq).toBe(6);
  });

  it('a record read while the agent is unchanged otherwise shows its newest state and state time together', async () => {
    const held = (await store.getAgent('a1'))!;
    clock.advance(30);
    await store.applyStates([state('a1', 4)], tabA);
    expect([held.state.seq, held.stateAt]).toEqual([4, 1_030]);
    expect(await store.getAgent('a1')).toBe(held);
  });

  it('returns the batch itself when every state is stored, and the stored ones in order when some are refused', async () => {
    const batch = [state('a1', 1), state('a2', 1)];
    expect((await store.applyStates(batch, tabA)).accepted).toBe(batch);
    const mixed = [state('a1', 2), state('zz', 2), state('a2', 2, { epoch: 5 }), state('a2', 3)];
    const result = await store.applyStates(mixed, tabA);
    expect(result.accepted).toEqual([mixed[0], mixed[3]]);
    expect(result.refused.map((r) => [r.index, r.reason])).toEqual([
      [1, 'unknown-agent'],
      [2, 'stale-epoch'],
    ]);
    // A refused state left the record as it was.
    expect((await store.getAgent('a2'))!.state.seq).toBe(3);
  });

  describe('the state rate kept beside the agent', () => {
    const limited = () => new Quotas({ ...DEFAULT_QUOTAS, statesPerAgentPerSecond: 2 }, clock, { quotaRefused() {} });
    const burst = (id: string, n: number, epoch?: number) => Array.from({ length: n }, (_, i) => state(id, i + 1, epoch === undefined ? {} : { epoch }));

    it('a command, a re-announce on the same connection or a new home does not refill the bucket', async () => {
      const quotas = limited();
      let rate = quotas.stateRate('c1');
      await store.applyStates(burst('a1', 4), tabA, rate);
      expect(rate.over).toEqual([]);
      await store.setCommand('a1', { kind: 'hold' });
      await store.setHome('a1', 'tab-a');
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      rate = quotas.stateRate('c1');
      expect((await store.applyStates(burst('a1', 1), tabA, rate)).accepted).toEqual([]);
      expect(rate.over).toEqual(['a1']);
    });

    it("a new owner's connection starts with a full bucket; the former one is refused as not the owner", async () => {
      const quotas = limited();
      await store.applyStates(burst('a1', 4), tabA, quotas.stateRate('c1'));
      await store.transferAgent('a1', worker);
      const workerRate = quotas.stateRate('cw');
      expect((await store.applyStates(burst('a1', 4, 2), worker, workerRate)).accepted).toHaveLength(4);
      expect(workerRate.over).toEqual([]);
      const formerRate = quotas.stateRate('c1');
      const former = await store.applyStates(burst('a1', 1), tabA, formerRate);
      expect([former.refused[0]?.reason, formerRate.over]).toEqual(['not-owner', []]);
    });

    it('keeps the refusal of over-rate states as it was worded', () => {
      const quotas = limited();
      expect(quotas.statesRefusal(['a1', 'a1', 'a2'], 'AgentStateBatch')).toEqual({
        message: "AgentStateBatch: quota: more than 2 states per second for agent 'a1' (3 states refused) (limit CAM_MAX_STATES_PER_AGENT_PER_SECOND=2)",
        agentIds: ['a1', 'a2'],
      });
      expect(quotas.statesRefusal(['a1'], 'AgentState').message).toBe("AgentState: quota: more than 2 states per second for agent 'a1' (limit CAM_MAX_STATES_PER_AGENT_PER_SECOND=2)");
    });

    it('admitStates (no store) refuses an over-rate agent by the connection table alone', () => {
      const quotas = limited();
      const batch = [...burst('a1', 5), state('a2', 1)];
      const { admitted, over } = quotas.admitStates('c1', batch);
      expect(admitted.map((s) => `${s.id}:${s.seq}`)).toEqual(['a1:1', 'a1:2', 'a1:3', 'a1:4', 'a2:1']);
      expect(over).toEqual(['a1']);
    });
  });
});
