import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, collect, connect, nextEvent, startCamHub, state, until } from './helpers';

// Only the owner may publish an agent's state or remove it; a refusal leaves the registry as it was.

describe('ownership', () => {
  let hub: RunningHub;
  const clients: CamClient[] = [];
  const open = async (ownerId: string) => {
    const c = await connect(hub, ownerId);
    clients.push(c);
    return c;
  };

  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await Promise.all(clients.map((c) => c.close()));
    await hub.close();
  });

  it('refuses a forged state from a non-owner; subscribers never see it and the registry keeps the owner state', async () => {
    const owner = await open('tab-a');
    const forger = await open('tab-b');
    const watcher = await open('tab-c');
    await watcher.subscribe({ topics: ['AgentState'] });
    const states = collect(watcher, 'AgentState');
    await owner.announce(announcement('own-1', 'tab-a'));
    owner.publishStates([state('own-1', 1, [10, 10, 10])]);
    await until(() => states.length === 1, 5_000, 'the owner state');

    const errors: Error[] = [];
    forger.onError((e) => errors.push(e));
    forger.publishStates([state('own-1', 2, [999, 999, 999])]);
    await until(() => errors.length === 1, 5_000, 'the refusal');
    expect(errors[0].message).toBe("AgentStateBatch: states.0.id: agent 'own-1' is owned by 'tab-a', not by 'tab-b'");

    // A later owner state arrives; the forged one never did.
    owner.publishStates([state('own-1', 3, [30, 30, 30])]);
    await until(() => states.length === 2, 5_000, 'the next owner state');
    expect(states.map((s) => s.seq)).toEqual([1, 3]);
    const snap = await watcher.getSnapshot();
    const agent = snap.agents.find((a) => a.announcement.id === 'own-1')!;
    expect(agent.state.position).toEqual([30, 30, 30]);
    expect(agent.announcement.ownerId).toBe('tab-a');
  });

  it('accepts the owned states of a mixed batch and names the refused one', async () => {
    const owner = await open('tab-mix');
    const other = await open('tab-mix-other');
    const watcher = await open('tab-mix-watch');
    await watcher.subscribe({ topics: ['AgentState'] });
    const states = collect(watcher, 'AgentState');
    await owner.announce(announcement('mine', 'tab-mix'));
    await other.announce(announcement('theirs', 'tab-mix-other'));
    const errors: Error[] = [];
    owner.onError((e) => errors.push(e));
    owner.publishStates([state('mine', 1), state('theirs', 1), state('ghost', 1)]);
    await until(() => errors.length === 1 && states.length === 1, 5_000, 'refusal and the accepted state');
    expect(errors[0].message).toBe(
      "AgentStateBatch: states.1.id: agent 'theirs' is owned by 'tab-mix-other', not by 'tab-mix' (2 of 3 states refused)",
    );
    expect(states[0].id).toBe('mine');
  });

  it('refuses removal by a non-owner and announcing under another owner id', async () => {
    const owner = await open('tab-rm');
    const other = await open('tab-rm-other');
    await owner.announce(announcement('keep-me', 'tab-rm'));
    await expect(other.removeAgent({ id: 'keep-me', reason: 'removed' })).rejects.toThrow(
      "AgentRemoved: id: agent 'keep-me' is owned by 'tab-rm', not by 'tab-rm-other'",
    );
    await expect(other.announce(announcement('keep-me', 'tab-rm-other'))).rejects.toThrow(
      "AgentAnnouncement: id: agent 'keep-me' is already owned by 'tab-rm'",
    );
    await expect(other.announce(announcement('spoof', 'tab-rm'))).rejects.toThrow(
      "AgentAnnouncement: ownerId: 'tab-rm' is not the caller's ownerId 'tab-rm-other' (from Hello)",
    );
    await expect(other.removeAgent({ id: 'nobody', reason: 'removed' })).rejects.toThrow("AgentRemoved: id: no agent 'nobody'");
    await expect(other.sendCommand({ agentId: 'nobody', issuedBy: 'tab-rm-other', command: { kind: 'land' } })).rejects.toThrow(
      "AgentCommand: agentId: no agent 'nobody'",
    );
    const snap = await other.getSnapshot();
    expect(snap.agents.find((a) => a.announcement.id === 'keep-me')?.announcement.ownerId).toBe('tab-rm');
    expect(snap.agents.find((a) => a.announcement.id === 'spoof')).toBeUndefined();
  });

  it('refuses a state with a stale epoch', async () => {
    const owner = await open('tab-epoch');
    const { epoch } = await owner.announce(announcement('ep-1', 'tab-epoch'));
    const errors: Error[] = [];
    owner.onError((e) => errors.push(e));
    owner.publishStates([{ ...state('ep-1', 1), epoch: epoch + 5 }]);
    await until(() => errors.length === 1, 5_000, 'the refusal');
    expect(errors[0].message).toBe(
      "AgentStateBatch: states.0.epoch: 6 is not the current ownership epoch 1 of agent 'ep-1'",
    );
    await owner.sendCommand({ agentId: 'ep-1', issuedBy: 'tab-epoch', command: { kind: 'land' } });
    owner.publishStates([{ ...state('ep-1', 2), epoch }]);
    const snap = await owner.getSnapshot();
    const agent = snap.agents.find((a) => a.announcement.id === 'ep-1')!;
    expect(agent.state.seq).toBe(2);
    expect(agent.command).toEqual({ kind: 'land' });
    expect(errors).toHaveLength(1);
  });

  it('lets the same owner reclaim its agents from a new connection, with a higher epoch', async () => {
    const first = await open('tab-reload');
    const watcher = await open('tab-reload-watch');
    await watcher.subscribe({ topics: ['OwnershipChanged', 'AgentRemoved'] });
    const removed = collect(watcher, 'AgentRemoved');
    await first.announce(announcement('reloaded', 'tab-reload'));
    const second = await open('tab-reload');
    const changed = nextEvent(watcher, 'OwnershipChanged', (c) => c.id === 'reloaded');
    const { epoch } = await second.announce(announcement('reloaded', 'tab-reload'));
    expect(epoch).toBe(2);
    expect(await changed).toEqual({ id: 'reloaded', ownerId: 'tab-reload', ownerKind: 'tab', epoch: 2, reason: 'reclaimed' });

    // The old connection no longer speaks for the agent, and its close does not remove it.
    const errors: Error[] = [];
    first.onError((e) => errors.push(e));
    first.publishStates([state('reloaded', 5)]);
    await until(() => errors.length === 1, 5_000, 'the refusal');
    expect(errors[0].message).toContain('held by another connection');
    await first.close();
    const snap = await second.getSnapshot();
    expect(snap.agents.find((a) => a.announcement.id === 'reloaded')?.epoch).toBe(2);
    expect(removed).toEqual([]);
  });
});
