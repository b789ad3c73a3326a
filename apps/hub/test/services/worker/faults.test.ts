import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { AgentState, OwnershipChanged } from '@cam/protocol';
import { rng } from '@cam/testing';
import type { RunningHub } from '../../../src/server';
import { announcement, connect, cutSocket, startHandoverHub, startWorker, state, until, type WorkerProcess } from './helpers';

// Process faults against a real hub with worker processes: a worker killed outright, agents held
// while no worker has room, and seeded random bursts of tab closes and reopens.

const GRACE_MS = 800;

/** Watches ownership from outside: every OwnershipChanged, and the epoch of every state delivered. */
class OwnershipWatch {
  readonly epochs = new Map<string, number>();
  readonly problems: string[] = [];
  constructor(client: CamClient) {
    client.on('OwnershipChanged', (o: OwnershipChanged) => {
      const before = this.epochs.get(o.id) ?? 0;
      if (o.epoch <= before) this.problems.push(`${o.id}: epoch went from ${before} to ${o.epoch}`);
      this.epochs.set(o.id, Math.max(before, o.epoch));
    });
    const onState = (s: AgentState) => {
      const current = this.epochs.get(s.id);
      // A state under an older epoch than an announced change: a second owner got through.
      if (current !== undefined && s.epoch !== undefined && s.epoch < current) this.problems.push(`${s.id}: state of epoch ${s.epoch} after epoch ${current}`);
    };
    client.on('AgentState', onState);
    client.on('AgentStateBatch', (b) => b.states.forEach(onState));
    client.on('AgentRemoved', (r) => this.epochs.delete(r.id));
  }
}

describe('worker faults', () => {
  let hub: RunningHub;
  const workers: WorkerProcess[] = [];
  let watcher: CamClient;
  let watch: OwnershipWatch;

  beforeAll(async () => {
    hub = await startHandoverHub({ graceMs: GRACE_MS, retryMs: 200 });
    workers.push(await startWorker(hub, 'worker-k1', 200), await startWorker(hub, 'worker-k2', 200));
    watcher = await connect(hub, 'fault-watcher', 'external');
    watch = new OwnershipWatch(watcher);
    await watcher.subscribe({ topics: ['OwnershipChanged', 'AgentRemoved', 'AgentState'] });
  });

  afterAll(async () => {
    await watcher?.close();
    for (const w of workers) await w.stop('SIGKILL');
    await hub?.close();
  });

  const ownersOf = async (prefix: string) => {
    const snap = await watcher.getSnapshot();
    return snap.agents.filter((a) => a.announcement.id.startsWith(prefix)).map((a) => ({ id: a.announcement.id, ownerId: a.announcement.ownerId, epoch: a.epoch }));
  };

  it('spreads adopted agents by free capacity, and a worker killed with SIGKILL passes them on at once (no grace period)', async () => {
    const tab = await connect(hub, 'tab-kill');
    const ids = Array.from({ length: 10 }, (_, i) => `kill-${i}`);
    for (const [i, id] of ids.entries()) await tab.announce(announcement(id, 'tab-kill', [i * 20, 0, 60]));
    await tab.close();
    const spread = await until(async () => {
      const owners = await ownersOf('kill-');
      return owners.length === 10 && owners.every((o) => o.ownerId.startsWith('worker-k')) ? owners : undefined;
    }, 2_000, 'both workers to own the agents');
    const onK1 = spread.filter((o) => o.ownerId === 'worker-k1').length;
    expect(onK1).toBe(5);

    const t0 = Date.now();
    await workers[0].stop('SIGKILL');
    const after = await until(async () => {
      const owners = await ownersOf('kill-');
      return owners.length === 10 && owners.every((o) => o.ownerId === 'worker-k2') ? owners : undefined;
    }, 10_000, 'worker-k2 to own every agent');
    // A sanity bound: that a worker's agents move at once (no grace) is pinned on a test clock in
    // apps/hub/test/cam/unit/handover.test.ts; bench/handover measures how fast.
    expect(Date.now() - t0).toBeLessThan(10_000);
    expect(new Set(after.map((o) => o.id)).size).toBe(10);
    // The survivor flies them: a state of every agent arrives under its new epoch.
    const fresh = new Set<string>();
    const off = watcher.on('AgentStateBatch', (b) => b.states.forEach((s) => s.epoch === after.find((o) => o.id === s.id)?.epoch && fresh.add(s.id)));
    const off2 = watcher.on('AgentState', (s) => s.epoch === after.find((o) => o.id === s.id)?.epoch && fresh.add(s.id));
    await until(() => fresh.size === 10, 2_000, 'states of all ten from worker-k2');
    off();
    off2();
    expect(watch.problems).toEqual([]);
    workers[0] = await startWorker(hub, 'worker-k3', 200);
  });

  it('holds agents while no worker has room and hands them over as soon as one has', async () => {
    const full = await startHandoverHub({ graceMs: GRACE_MS, retryMs: 200 });
    try {
      const tab = await connect(full, 'tab-held');
      await tab.announce(announcement('held-1', 'tab-held', [0, 0, 40]));
      await tab.close();
      await new Promise((r) => setTimeout(r, 300));
      expect(full.handover!.heldAgents()).toEqual(['held-1']);
      expect((await full.cam.store.getAgent('held-1'))?.ownerId).toBe('tab-held');
      const late = await startWorker(full, 'worker-late', 5);
      try {
        await until(async () => (await full.cam.store.getAgent('held-1'))?.ownerId === 'worker-late', 2_000, 'the late worker to adopt');
        expect(full.handover!.heldAgents()).toEqual([]);
      } finally {
        await late.stop('SIGKILL');
      }
      // Its worker died and no other is there: held again, not lost.
      await until(() => full.handover!.heldAgents().includes('held-1'), 2_000, 'the agent to be held again');
      expect(await full.cam.store.getAgent('held-1')).toBeDefined();
    } finally {
      await full.close();
    }
  });

  // Pinned seeds; CAM_FUZZ_SEEDS=4,5,6 explores more (pin any that fails here as a named test).
  const extra = (process.env.CAM_FUZZ_SEEDS ?? '').split(',').filter(Boolean).map(Number);
  for (const seed of [1, 2, 3, ...extra]) {
    it(`seeded bursts of tab closes and reopens never leave an agent with two owners or none (seed ${seed})`, async () => {
      await fuzz(seed);
    });
  }

  /** Simulated tabs: each owns agents, publishes their states, closes cleanly or abruptly, comes back. */
  async function fuzz(seed: number): Promise<void> {
    const random = rng(seed);
    const pick = <T>(list: readonly T[]): T => list[Math.floor(random() * list.length)];
    const prefix = `f${seed}-`;
    const tabIds = [0, 1, 2, 3].map((i) => `tab-${prefix}${i}`);
    interface SimTab { client: CamClient; owned: Map<string, number>; timer: NodeJS.Timeout; seq: number }
    const open = new Map<string, SimTab>();
    /** connectionId -> when it went away (or undefined while live). */
    const gone = new Map<string, number>();
    const alive = new Set<string>(); // agents that should exist
    let next = 0;

    const openTab = async (ownerId: string) => {
      const client = await connect(hub, ownerId, 'tab', { statefulReconnect: false });
      const owned = new Map<string, number>();
      // A tab slow to notice: half the agents it loses it goes on publishing for a while, under the old epoch.
      const lost = new Map<string, number>();
      client.on('OwnershipChanged', (o) => {
        if (o.ownerId === ownerId) {
          owned.set(o.id, o.epoch);
          lost.delete(o.id);
          return;
        }
        const had = owned.get(o.id);
        owned.delete(o.id);
        if (had !== undefined && random() < 0.5) {
          lost.set(o.id, had);
          setTimeout(() => lost.delete(o.id), 500);
        }
      });
      client.onError(() => undefined);
      const snap = await client.subscribe({ topics: ['OwnershipChanged'] });
      for (const a of snap.agents) if (a.announcement.ownerId === ownerId) owned.set(a.announcement.id, a.epoch);
      const tab: SimTab = { client, owned, seq: 1, timer: setInterval(() => {
        const states = [...owned, ...lost].map(([id, epoch]) => ({ ...state(id, ++tab.seq, [0, 0, 30]), epoch }));
        if (states.length > 0) client.publishStates(states);
      }, 100) };
      open.set(ownerId, tab);
    };
    const closeTab = async (ownerId: string, abrupt: boolean) => {
      const tab = open.get(ownerId)!;
      open.delete(ownerId);
      clearInterval(tab.timer);
      const id = tab.client.connectionId;
      if (abrupt) cutSocket(tab.client);
      else await tab.client.close();
      gone.set(id, Date.now());
      if (abrupt) void tab.client.close().catch(() => undefined);
    };
    const check = async (when: string) => {
      const snap = await watcher.getSnapshot();
      const ours = snap.agents.filter((a) => a.announcement.id.startsWith(prefix));
      const seen = new Set(ours.map((a) => a.announcement.id));
      for (const id of alive) if (!seen.has(id)) throw new Error(`${when}: agent ${id} was lost`);
      for (const id of seen) if (!alive.has(id)) throw new Error(`${when}: agent ${id} should have been removed`);
      const now = Date.now();
      for (const a of ours) {
        const record = await hub.cam.store.getAgent(a.announcement.id);
        const left = record ? gone.get(record.connectionId) : undefined;
        // Owned by a connection that went away longer ago than the grace period (plus generous slack for
        // a loaded machine; the grace timing itself is pinned on a test clock in apps/hub/test/cam/unit): nobody flies it.
        if (left !== undefined && now - left > GRACE_MS + 5_000) throw new Error(`${when}: agent ${a.announcement.id} still belongs to '${a.announcement.ownerId}', gone ${now - left} ms ago`);
      }
      if (watch.problems.length > 0) throw new Error(`${when}: ${watch.problems.join('; ')}`);
    };

    try {
      for (let step = 0; step < 60; step++) {
        const closed = tabIds.filter((id) => !open.has(id));
        const live = [...open.keys()];
        const roll = random();
        if (roll < 0.2 && closed.length > 0) {
          await openTab(pick(closed));
        } else if (roll < 0.5 && live.length > 0) {
          await closeTab(pick(live), random() < 0.5);
        } else if (roll < 0.75 && live.length > 0) {
          const ownerId = pick(live);
          const id = `${prefix}a${next++}`;
          const { epoch } = await open.get(ownerId)!.client.announce(announcement(id, ownerId, [next, 0, 30]));
          open.get(ownerId)!.owned.set(id, epoch);
          alive.add(id);
        } else if (roll < 0.8 && live.length > 0) {
          // Hand one over on purpose while still connected (the tab may go on publishing it: refused).
          const tab = open.get(pick(live))!;
          const mine = [...tab.owned.keys()];
          if (mine.length > 0) await tab.client.releaseAgents({ ids: [pick(mine)] });
        } else if (roll < 0.88 && live.length > 0) {
          const tab = open.get(pick(live))!;
          const mine = [...tab.owned.keys()];
          if (mine.length > 0) {
            const id = pick(mine);
            await tab.client.removeAgent({ id, reason: 'removed' });
            tab.owned.delete(id);
            alive.delete(id);
          }
        } else if (alive.size > 0) {
          await watcher.sendCommand({ agentId: pick([...alive]), command: { kind: 'hold' }, issuedBy: 'fault-watcher' });
        }
        await new Promise((r) => setTimeout(r, Math.floor(random() * 250)));
        await check(`seed ${seed}, step ${step}`);
      }
      // The last tabs leave, some abruptly: their agents must reach a worker once the grace period is over.
      for (const id of [...open.keys()]) await closeTab(id, random() < 0.5);
      // Settled: every agent that was not removed is owned by a live worker.
      await until(async () => {
        const owners = await ownersOf(prefix);
        return owners.length === alive.size && owners.every((o) => o.ownerId.startsWith('worker-')) ? owners : undefined;
      }, GRACE_MS + 3_000, `seed ${seed}: workers to own all ${alive.size} agents`);
      await check(`seed ${seed}, settled`);
    } finally {
      for (const tab of open.values()) {
        clearInterval(tab.timer);
        await tab.client.close().catch(() => undefined);
      }
      for (const id of alive) await hub.handover!.idle().then(() => hub.cam.ownership.remove(id, 'operator'));
    }
  }
});
