import { afterAll, beforeAll, describe, expect, it, vi } from 'vitest';
import type { CamClient } from '@cam/client';
import { CLIENT_METHODS, validate, type AgentState, type StatesRefused } from '@cam/protocol';
import type { RunningHub } from '../../src/server';
import { announcement, collect, connect, RawCamSocket, startCamHub, state, until, within } from './helpers';

// The state path: a publisher never gets its own states back (events it publishes still reach it),
// states go out as non-blocking sends (no invocation id, no completion), the hub runs them in order
// with the sender's other calls, and a refused state still reaches its sender (StatesRefused) and
// /metrics (once per refused state).

async function rejected(hub: RunningHub, reason: string): Promise<number> {
  const text = await (await fetch(`${hub.url}/metrics`)).text();
  const line = text.split('\n').find((l) => l.startsWith(`cam_rejected_messages_total{reason="${reason}"}`));
  return Number(line?.split(' ').pop() ?? Number.NaN);
}

function refusalOf(message: { arguments?: unknown[] }): StatesRefused {
  const result = validate('StatesRefused', CLIENT_METHODS.StatesRefused, message.arguments?.[0]);
  if (!result.ok) throw new Error(result.error);
  return result.value;
}

describe('state path', () => {
  let hub: RunningHub;
  const clients: CamClient[] = [];
  const sockets: RawCamSocket[] = [];
  const open = async (ownerId: string) => {
    const c = await connect(hub, ownerId);
    clients.push(c);
    return c;
  };
  const raw = async (ownerId: string) => {
    const socket = await RawCamSocket.open(hub);
    sockets.push(socket);
    expect((await socket.invoke('Hello', { protocolVersion: 1, ownerId, ownerKind: 'external' })).error).toBeUndefined();
    return socket;
  };

  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    for (const s of sockets) s.close();
    await Promise.all(clients.map((c) => c.close()));
    await hub.close();
  });

  it('does not echo states to their publisher, single or batched, while other subscribers get them', async () => {
    const publisher = await open('tab-echo-pub');
    const single = await open('tab-echo-single');
    const batched = await open('tab-echo-batched');
    await publisher.subscribe({ topics: ['AgentState', 'AgentStateBatch', 'NoFlyZone'] });
    await single.subscribe({ topics: ['AgentState'] });
    await batched.subscribe({ topics: ['AgentState'], batched: true });
    const echoedSingle = collect(publisher, 'AgentState');
    const echoedBatches = collect(publisher, 'AgentStateBatch');
    const gotSingle = collect(single, 'AgentState');
    const gotBatched = collect(batched, 'AgentStateBatch');
    await publisher.announce(announcement('echo-1', 'tab-echo-pub'));
    await publisher.announce(announcement('echo-2', 'tab-echo-pub'));
    for (let seq = 1; seq <= 5; seq++) publisher.publishStates([state('echo-1', seq), state('echo-2', seq)]);
    await until(() => gotSingle.filter((s) => s.id === 'echo-1').at(-1)?.seq === 5, 5_000, 'the last single state');
    await until(() => gotBatched.at(-1)?.states.some((s) => s.seq === 5) === true, 5_000, 'the last batch');
    // Events still reach their sender: a service that publishes a zone and reacts to zones sees its own.
    const zones = collect(publisher, 'NoFlyZone');
    await publisher.publishNoFlyZone({ id: 'echo-zone', area: { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 100 }, active: true });
    await until(() => zones.length === 1, 5_000, 'the publisher\'s own zone');
    // The zone's round trip came after every state: nothing of them can still be on its way.
    expect(echoedSingle).toEqual([]);
    expect(echoedBatches).toEqual([]);
  });

  it('does not echo to a publisher subscribed to its own agents only', async () => {
    const publisher = await open('tab-echo-narrow');
    const other = await open('tab-echo-narrow-watch');
    await publisher.subscribe({ topics: ['AgentState'], agentIds: ['narrow-1'] });
    await publisher.subscribe({ topics: ['AgentStateBatch'], agentIds: ['narrow-1'] });
    await other.subscribe({ topics: ['AgentState'], agentIds: ['narrow-1'] });
    const echoedSingle = collect(publisher, 'AgentState');
    const echoedBatches = collect(publisher, 'AgentStateBatch');
    const got = collect(other, 'AgentState');
    await publisher.announce(announcement('narrow-1', 'tab-echo-narrow'));
    publisher.publishStates([state('narrow-1', 1)]);
    await until(() => got.length === 1, 5_000, 'the state at the other subscriber');
    await publisher.getSnapshot();
    expect(echoedSingle).toEqual([]);
    expect(echoedBatches).toEqual([]);
  });

  it('the client sends states without an invocation, and a refusal still reaches onError', async () => {
    const owner = await open('tab-send-owner');
    const forger = await open('tab-send-forger');
    const invoke = vi.spyOn(forger['connection'], 'invoke');
    const send = vi.spyOn(forger['connection'], 'send');
    await owner.announce(announcement('send-1', 'tab-send-owner'));
    const errors: Error[] = [];
    forger.onError((e) => errors.push(e));
    const before = await rejected(hub, 'not-owner');
    forger.publishStates([state('send-1', 1)]);
    await within(new Promise<void>((resolve) => forger.onError(() => resolve())), 5_000, 'the refusal on onError');
    expect(errors.map((e) => e.message)).toEqual(["AgentStateBatch: states.0.id: agent 'send-1' is owned by 'tab-send-owner', not by 'tab-send-forger'"]);
    expect(send.mock.calls.map((c) => c[0])).toEqual(['PublishStates']);
    expect(invoke.mock.calls.map((c) => c[0])).not.toContain('PublishStates');
    expect(await rejected(hub, 'not-owner')).toBe(before + 1);
  });

  it('a non-blocking refused batch gets no completion, a StatesRefused naming the agents, and counts once per state', async () => {
    const owner = await open('tab-nb-owner');
    await owner.announce(announcement('nb-1', 'tab-nb-owner'));
    await owner.announce(announcement('nb-2', 'tab-nb-owner'));
    const socket = await raw('py-nb');
    expect((await socket.invoke('Announce', announcement('nb-mine', 'py-nb', 'external'))).error).toBeUndefined();
    const before = await rejected(hub, 'not-owner');
    socket.send('PublishStates', { states: [state('nb-mine', 1), state('nb-1', 1), state('nb-2', 1)] });
    const [notice] = await socket.calls('StatesRefused');
    expect(refusalOf(notice)).toEqual({
      method: 'PublishStates',
      reason: 'not-owner',
      message: "AgentStateBatch: states.1.id: agent 'nb-1' is owned by 'tab-nb-owner', not by 'py-nb' (2 of 3 states refused)",
      agentIds: ['nb-1', 'nb-2'],
    });
    expect(await rejected(hub, 'not-owner')).toBe(before + 2);
    // The state of its own agent went through.
    const snapshot = await owner.getSnapshot();
    expect(snapshot.agents.find((a) => a.announcement.id === 'nb-mine')?.state.seq).toBe(1);
  });

  it('a schema refusal of a sent state reaches the sender with the same text an invocation gets', async () => {
    const socket = await raw('py-nb-invalid');
    expect((await socket.invoke('Announce', announcement('nbi-1', 'py-nb-invalid', 'external'))).error).toBeUndefined();
    const bad = { ...state('nbi-1', 1), position: [0, 'north', 50] };
    socket.send('PublishState', bad);
    const [notice] = await socket.calls('StatesRefused');
    const invoked = await socket.invoke('PublishState', bad);
    expect(refusalOf(notice)).toEqual({ method: 'PublishState', reason: 'invalid', message: invoked.error });
    expect(invoked.error).toBe('AgentState: position.1: Invalid input: expected number, received string');
    // The invocation also got its notice, after the one of the send.
    await socket.calls('StatesRefused', 2);
  });

  it('runs sent states in order with the sender\'s invocations: an Announce then its states at once', async () => {
    const watcher = await open('tab-order-watch');
    await watcher.subscribe({ topics: ['AgentState'] });
    const got: AgentState[] = collect(watcher, 'AgentState');
    const socket = await raw('py-order');
    // Written back to back, without waiting for the Announce's completion: the states must come after it.
    const announced = socket.invoke('Announce', announcement('order-1', 'py-order', 'external'));
    for (let seq = 1; seq <= 20; seq++) socket.send('PublishState', state('order-1', seq));
    expect((await announced).error).toBeUndefined();
    await until(() => got.at(-1)?.seq === 20, 5_000, 'the last state');
    // A receiver that falls behind may skip states (coalescing), never see them out of order.
    const seqs = got.map((s) => s.seq);
    expect(seqs).toEqual([...seqs].sort((a, b) => a - b));
    expect(socket.received.filter((m) => m.target === 'StatesRefused')).toEqual([]);
  });
});
