// The WorldStore contract: every check-and-change call, its indexes and its clock. Run against
// each store (memory-store.test.ts, ../redis/redis-store.test.ts) so they cannot drift apart.
import { afterEach, beforeEach, describe, expect, it } from 'vitest';
import type { ConvoyPlan, NoFlyZone, SarOperation } from '@cam/protocol';
import type { Session } from '../../../../src/cam/session';
import type { OwnerRef, WorldStore } from '../../../../src/cam/store';
import { ManualClock } from '../../../../src/signalr/clock';
import { DEFAULT_QUOTAS, Quotas } from '../../../../src/cam/quotas';
import { until } from '@cam/testing';
import { announcement, state } from './samples';

export interface MadeStore {
  store: WorldStore;
  close?(): Promise<void>;
}

/** The contract suite for one store; `make` builds an empty store stamping states with `clock`. */
export function worldStoreContract(make: (clock: ManualClock) => Promise<MadeStore>): void {
  const tabA: OwnerRef = { ownerId: 'tab-a', ownerKind: 'tab', connectionId: 'c1' };
  const tabAAgain: OwnerRef = { ownerId: 'tab-a', ownerKind: 'tab', connectionId: 'c2' };
  const tabB: OwnerRef = { ownerId: 'tab-b', ownerKind: 'tab', connectionId: 'c3' };
  const worker: OwnerRef = { ownerId: 'w-1', ownerKind: 'worker', connectionId: 'cw' };

  let clock: ManualClock;
  let store: WorldStore;
  let made: MadeStore;
  beforeEach(async () => {
    clock = new ManualClock(1_000);
    made = await make(clock);
    store = made.store;
  });
  afterEach(async () => {
    await made.close?.();
  });

  const idsOf = async (connectionId: string) => (await store.agentsOfConnection(connectionId)).map((r) => r.announcement.id).sort();

  describe('claimAgent', () => {
    it('creates at epoch 1 with the owner stamped into the announcement and the state time from the clock', async () => {
      const result = await store.claimAgent(announcement('a1', 'ignored', 'external'), tabA);
      expect(result).toMatchObject({ ok: true, created: true, previous: undefined });
      if (!result.ok) throw new Error('unreachable');
      expect(result.record).toMatchObject({ ownerId: 'tab-a', ownerKind: 'tab', connectionId: 'c1', epoch: 1, stateAt: 1_000 });
      expect(result.record.announcement).toMatchObject({ ownerId: 'tab-a', ownerKind: 'tab', epoch: 1 });
      expect(await idsOf('c1')).toEqual(['a1']);
    });

    it('keeps the epoch on the same connection, raises it from a new connection of the same owner, keeps the command', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.setCommand('a1', { kind: 'hold' });
      clock.advance(10);
      const same = await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      expect(same).toMatchObject({ ok: true, created: false, record: { epoch: 1, stateAt: 1_010, command: { kind: 'hold' } } });
      const again = await store.claimAgent(announcement('a1', 'tab-a'), tabAAgain);
      expect(again).toMatchObject({ ok: true, created: false, record: { epoch: 2, connectionId: 'c2' }, previous: { epoch: 1, connectionId: 'c1' } });
      expect(await idsOf('c1')).toEqual([]);
      expect(await idsOf('c2')).toEqual(['a1']);
    });

    it("refuses another owner's agent and leaves it untouched", async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      const before = await store.getAgent('a1');
      const result = await store.claimAgent(announcement('a1', 'tab-b'), tabB);
      expect(result).toEqual({ ok: false, current: before });
      expect(await store.getAgent('a1')).toEqual(before);
      expect(await idsOf('c3')).toEqual([]);
    });
  });

  describe('applyStates', () => {
    it('stores what the owner holds on its connection and epoch, refuses the rest by index and reason, and stamps the clock time', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.claimAgent(announcement('a2', 'tab-a'), tabA);
      await store.claimAgent(announcement('b1', 'tab-b'), tabB);
      clock.advance(250);
      const result = await store.applyStates([state('a1', 1), state('zz', 1), state('b1', 1), state('a2', 1, { epoch: 7 }), state('a2', 2, { epoch: 1 })], tabA);
      expect(result.accepted.map((s) => `${s.id}:${s.seq}`)).toEqual(['a1:1', 'a2:2']);
      expect(result.refused.map((r) => [r.index, r.reason])).toEqual([
        [1, 'unknown-agent'],
        [2, 'not-owner'],
        [3, 'stale-epoch'],
      ]);
      expect(result.refused[0].message).toBe("id: no agent 'zz'; announce it first");
      expect(await store.getAgent('a1')).toMatchObject({ state: { seq: 1 }, stateAt: 1_250 });
      expect(await store.getAgent('b1')).toMatchObject({ state: { seq: 0 }, stateAt: 1_000 });
    });

    it('refuses the same owner on an old connection', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.claimAgent(announcement('a1', 'tab-a'), tabAAgain);
      const result = await store.applyStates([state('a1', 1)], tabA);
      expect(result.accepted).toEqual([]);
      expect(result.refused).toEqual([{ index: 0, reason: 'not-owner', message: "id: agent 'a1' is held by another connection of 'tab-a'; announce it again to reclaim it" }]);
    });

    it('with a state rate, takes every state from its agent\'s rate first: one over it is neither stored nor refused, refusal indices stay the batch\'s', async () => {
      const quotas = new Quotas({ ...DEFAULT_QUOTAS, statesPerAgentPerSecond: 1 }, clock, { quotaRefused() {} });
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.claimAgent(announcement('b1', 'tab-b'), tabB);
      // Bursts of twice the rate: two states of a1 pass, the third is over.
      const rate = quotas.stateRate('c1');
      const result = await store.applyStates([state('a1', 1), state('a1', 2), state('a1', 3), state('zz', 1), state('b1', 1)], tabA, rate);
      expect(result.accepted.map((s) => `${s.id}:${s.seq}`)).toEqual(['a1:1', 'a1:2']);
      expect(result.refused.map((r) => [r.index, r.reason])).toEqual([
        [3, 'unknown-agent'],
        [4, 'not-owner'],
      ]);
      expect(rate.over).toEqual(['a1']);
      expect((await store.getAgent('a1'))!.state.seq).toBe(2);
      // A second later one more state fits.
      clock.advance(1_000);
      const later = quotas.stateRate('c1');
      expect((await store.applyStates([state('a1', 4), state('a1', 5)], tabA, later)).accepted.map((s) => s.seq)).toEqual([4]);
      expect(later.over).toEqual(['a1']);
      expect((await store.getAgent('a1'))!.state.seq).toBe(4);
    });

    it('an empty batch changes nothing', async () => {
      expect(await store.applyStates([], tabA)).toEqual({ accepted: [], refused: [] });
    });
  });

  describe('setCommand, removeAgent, transferAgent', () => {
    it('setCommand records the active command; undefined for an unknown agent', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      expect(await store.setCommand('a1', { kind: 'hold' })).toMatchObject({ command: { kind: 'hold' } });
      expect(await store.setCommand('zz', { kind: 'hold' })).toBeUndefined();
    });

    it('removeAgent checks the owner unless the hub removes it, and unindexes the connection', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.claimAgent(announcement('a2', 'tab-a'), tabA);
      expect(await store.removeAgent('a1', tabB)).toMatchObject({ ok: false, reason: 'not-owner' });
      expect(await store.removeAgent('a1', tabAAgain)).toMatchObject({ ok: false, reason: 'not-owner' });
      expect(await store.removeAgent('zz', tabA)).toEqual({ ok: false, reason: 'unknown-agent', message: "id: no agent 'zz'" });
      expect(await store.removeAgent('a1', tabA)).toMatchObject({ ok: true, record: { announcement: { id: 'a1' } } });
      expect(await store.removeAgent('a2', null)).toMatchObject({ ok: true });
      expect(await store.getAgent('a1')).toBeUndefined();
      expect(await store.agentsOfConnection('c1')).toEqual([]);
    });

    it('transferAgent raises the epoch, moves the index and keeps state, state time and command', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.setCommand('a1', { kind: 'hold' });
      clock.advance(5);
      await store.applyStates([state('a1', 3)], tabA);
      const moved = await store.transferAgent('a1', worker);
      expect(moved).toMatchObject({ ownerId: 'w-1', ownerKind: 'worker', connectionId: 'cw', epoch: 2, state: { seq: 3 }, stateAt: 1_005, command: { kind: 'hold' } });
      expect(moved!.announcement).toMatchObject({ ownerId: 'w-1', ownerKind: 'worker', epoch: 2 });
      expect(await idsOf('c1')).toEqual([]);
      expect(await idsOf('cw')).toEqual(['a1']);
      expect(await store.transferAgent('zz', worker)).toBeUndefined();
      // The former owner is refused from now on.
      expect((await store.applyStates([state('a1', 4)], tabA)).refused[0].reason).toBe('not-owner');
    });

    it('counts agents by owner kind', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.claimAgent(announcement('a2', 'tab-a'), tabA);
      await store.claimAgent(announcement('w1', 'w-1', 'worker'), worker);
      expect(await store.countAgentsByOwnerKind()).toEqual({ tab: 2, worker: 1 });
    });

    it('transferAgent with an expectation moves the agent only while it is on that connection and epoch', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      expect(await store.transferAgent('a1', worker, { connectionId: 'c9', epoch: 1 })).toBeUndefined();
      expect(await store.transferAgent('a1', worker, { connectionId: 'c1', epoch: 2 })).toBeUndefined();
      expect(await store.getAgent('a1')).toMatchObject({ connectionId: 'c1', epoch: 1 });
      expect(await store.transferAgent('a1', worker, { connectionId: 'c1', epoch: 1 })).toMatchObject({ connectionId: 'cw', epoch: 2 });
    });
  });

  describe('issuers and owners', () => {
    const zoneBy = (issuedBy: string): NoFlyZone => ({ id: 'z1', active: true, issuedBy, area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 100 }, floor: 0, ceiling: 300 });

    it("keeps another owner's zone unless the issuer overrides it; a service takes over what no service published", async () => {
      expect(await store.putZone(zoneBy('tab-a'), { ownerId: 'tab-a', ownerKind: 'tab', override: false })).toEqual({ ok: true });
      expect(await store.putZone(zoneBy('tab-b'), { ownerId: 'tab-b', ownerKind: 'tab', override: false })).toEqual({ ok: false, issuedBy: 'tab-a' });
      expect(await store.putZone(zoneBy('svc'), { ownerId: 'svc', ownerKind: 'service', override: false })).toEqual({ ok: true });
      expect(await store.putZone(zoneBy('svc-2'), { ownerId: 'svc-2', ownerKind: 'service', override: false })).toEqual({ ok: false, issuedBy: 'svc' });
      expect(await store.putZone(zoneBy('op'), { ownerId: 'op', ownerKind: 'tab', override: true })).toEqual({ ok: true });
      expect((await store.contents()).zones).toMatchObject([{ id: 'z1', issuedBy: 'op' }]);
    });

    it("an operation a service only announced may be taken over by another service; once active it is the taker's", async () => {
      const op = (status: SarOperation['status'], issuedBy: string) => ({ id: 'op9', status, issuedBy }) as SarOperation;
      const svc = (ownerId: string) => ({ ownerId, ownerKind: 'service' as const, override: false });
      expect(await store.putOperation(op('announced', 'runner'), svc('runner'))).toEqual({ ok: true });
      expect(await store.putOperation(op('announced', 'tab-b'), { ownerId: 'tab-b', ownerKind: 'tab', override: false })).toEqual({ ok: false, issuedBy: 'runner' });
      expect(await store.putOperation(op('active', 'sar'), svc('sar'))).toEqual({ ok: true });
      expect(await store.putOperation(op('active', 'sar-2'), svc('sar-2'))).toEqual({ ok: false, issuedBy: 'sar' });
      expect((await store.contents()).operations).toMatchObject([{ id: 'op9', status: 'active', issuedBy: 'sar' }]);
    });

    it('claimOwner creates once, then needs the token or the bound subject', async () => {
      expect(await store.claimOwner({ ownerId: 'o1', fresh: 'secret-1', sub: 'alice' })).toEqual({ ok: true, token: 'secret-1', created: true });
      expect(await store.claimOwner({ ownerId: 'o1', fresh: 'secret-2', presented: 'secret-1' })).toEqual({ ok: true, token: 'secret-1', created: false });
      expect(await store.claimOwner({ ownerId: 'o1', fresh: 'secret-2', presented: 'wrong' })).toEqual({ ok: false, why: 'token' });
      expect(await store.claimOwner({ ownerId: 'o1', fresh: 'secret-2', sub: 'alice' })).toEqual({ ok: true, token: 'secret-1', created: false });
      expect(await store.claimOwner({ ownerId: 'o1', fresh: 'secret-2', sub: 'bob', presented: 'secret-1' })).toEqual({ ok: false, why: 'subject', boundTo: 'alice' });
      expect(await store.getOwner('o1')).toEqual({ ownerId: 'o1', token: 'secret-1', sub: 'alice' });
    });
  });

  describe('zones, operations, convoys, contents, sessions', () => {
    const zone = (active: boolean): NoFlyZone => ({ id: 'z1', active, area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 100 }, floor: 0, ceiling: 300 });
    const operation = (status: SarOperation['status']) => ({ id: 'op1', status }) as SarOperation;
    const convoy = (status: ConvoyPlan['status']) => ({ id: 'cv1', status }) as ConvoyPlan;

    it('keeps what is live and deletes what was lifted, ended or disbanded', async () => {
      await store.putZone(zone(true));
      await store.putOperation(operation('active'));
      await store.putConvoy(convoy('forming'));
      let contents = await store.contents();
      expect([contents.zones.length, contents.operations.length, contents.convoys.length]).toEqual([1, 1, 1]);
      await store.putZone(zone(false));
      await store.putOperation(operation('ended'));
      await store.putConvoy(convoy('disbanded'));
      contents = await store.contents();
      expect([contents.zones.length, contents.operations.length, contents.convoys.length]).toEqual([0, 0, 0]);
    });

    it('contents restricts agents to the ids asked for, skipping unknown ones', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.claimAgent(announcement('a2', 'tab-a'), tabA);
      expect((await store.contents(new Set(['a2', 'zz']))).agents.map((a) => a.announcement.id)).toEqual(['a2']);
      expect((await store.contents()).agents).toHaveLength(2);
    });

    it('keeps the hand-over records: home with the agent (through transfers and re-announces), held agents with their first time', async () => {
      await store.claimAgent(announcement('a1', 'tab-a'), tabA);
      await store.setHome('a1', 'tab-a');
      await store.setHome('zz', 'tab-a');
      expect(await store.getAgent('zz')).toBeUndefined();
      expect(await store.transferAgent('a1', worker)).toMatchObject({ home: 'tab-a' });
      expect(await store.getAgent('a1')).toMatchObject({ home: 'tab-a', ownerId: 'w-1' });
      await store.setHome('a1', undefined);
      expect((await store.getAgent('a1'))!.home).toBeUndefined();
      await store.holdAgents(new Map([['a1', 5], ['a2', 6]]));
      await store.holdAgents(new Map([['a1', 9]]));
      expect(await store.heldAgents()).toEqual(new Map([['a1', 5], ['a2', 6]]));
      await store.unholdAgents(['a2']);
      expect([...(await store.heldAgents()).keys()]).toEqual(['a1']);
      await store.removeAgent('a1', null);
      expect((await store.heldAgents()).size).toBe(0);
    });

    it('service leases: one holder at a time, renewed by it, released only by it, taken over once expired', async () => {
      expect(await store.acquireLease('sar', 'op1', 'svc-a', 60_000)).toEqual({ held: true, holder: 'svc-a', ttlMs: 60_000 });
      expect(await store.acquireLease('sar', 'op1', 'svc-b', 60_000)).toMatchObject({ held: false, holder: 'svc-a' });
      // Another kind or id is another lease.
      expect(await store.acquireLease('convoy', 'op1', 'svc-b', 60_000)).toMatchObject({ held: true, holder: 'svc-b' });
      expect(await store.acquireLease('sar', 'op1', 'svc-a', 60_000)).toMatchObject({ held: true });
      expect(await store.releaseLease('sar', 'op1', 'svc-b')).toBe(false);
      expect(await store.releaseLease('sar', 'op1', 'svc-a')).toBe(true);
      expect(await store.acquireLease('sar', 'op1', 'svc-b', 50)).toMatchObject({ held: true, holder: 'svc-b' });
      // svc-b stops renewing: its lease expires (memory: on the store's clock; Redis: the key's own expiry).
      await until(
        async () => {
          clock.advance(20);
          return (await store.acquireLease('sar', 'op1', 'svc-a', 60_000)).held;
        },
        5_000,
        'the expired lease to be taken over',
      );
    });

    it('puts, lists and deletes sessions', async () => {
      const session: Session = { connectionId: 'c1', ownerId: 'tab-a', ownerKind: 'tab', protocol: 'json', since: 0 };
      await store.putSession(session);
      expect(await store.listSessions()).toMatchObject([session]);
      await store.deleteSession('c1');
      expect(await store.listSessions()).toEqual([]);
    });
  });
}
