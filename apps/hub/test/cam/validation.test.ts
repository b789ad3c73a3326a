import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient } from '@cam/client';
import { HUB_METHOD_NAMES, HUB_METHODS, TOPICS, type HubMethodName, type TopicName } from '@cam/protocol';
import type { RunningHub } from '../../src/server';
import { announcement, connect, RawCamSocket, startCamHub, state } from './helpers';

// Every inbound message is checked against its schema: a bad one is answered with an error naming
// topic, field and problem, and nothing of it reaches any other client.

const zoneArea = { kind: 'circle', center: { lat: 37.78, lon: -122.39 }, radius: 300 };
const plan = {
  id: 'c1',
  leaderId: 'v1',
  members: ['v1'],
  nominalRoute: [[0, 0, 100], [10, 0, 100]],
  route: [[0, 0, 100], [10, 0, 100]],
  revision: 0,
  params: { beta: 1, sigma: 200, spacing: 50, minSeparation: 20 },
  speed: 20,
  status: 'forming',
};

/** [method, argument, expected message (exact string or pattern)] */
const CASES: [HubMethodName, unknown, string | RegExp][] = [
  ['Hello', { protocolVersion: 1, ownerId: 'has space', ownerKind: 'tab' }, 'Hello: ownerId: must contain only letters, digits and . _ : @ -'],
  ['Hello', { protocolVersion: 1, ownerId: 'raw', ownerKind: 'robot' }, /^Hello: ownerKind: /],
  ['Subscribe', { topics: ['Weather'] }, /^Subscription: topics\.0: /],
  ['Subscribe', { topics: [] }, /^Subscription: topics: /],
  ['Announce', { ...announcement('bad-1', 'raw'), state: { ...state('bad-1', 0), position: [0, 'x', 0] } }, /^AgentAnnouncement: state\.position\.1: /],
  ['Announce', { ...announcement('bad-2', 'raw'), type: 'blimp' }, /^AgentAnnouncement: type: /],
  ['Announce', { ...announcement('bad-3', 'raw', 'external'), state: state('other-id', 0) }, "AgentAnnouncement: state.id: 'other-id' must equal id 'bad-3'"],
  ['PublishState', { ...state('a', 1), position: [1, 2, null] }, /^AgentState: position\.2: /],
  ['PublishState', { ...state('a', 1), seq: -1 }, /^AgentState: seq: /],
  ['PublishState', undefined, /PublishState/],
  ['PublishState', 'not a state', /^AgentState: \(message\): /],
  ['PublishStates', { states: [] }, /^AgentStateBatch: states: /],
  ['PublishStates', { states: [state('ok', 1), { ...state('b', 1), mode: 'loop' }] }, /^AgentStateBatch: states\.1\.mode: /],
  ['SendCommand', { agentId: 'a', issuedBy: 'raw', command: { kind: 'fly' } }, /^AgentCommand: command\.kind: /],
  ['SendCommand', { agentId: 'a', issuedBy: 'raw', command: { kind: 'waypoints', waypoints: [] } }, /^AgentCommand: command\.waypoints: /],
  ['SendCommand', { agentId: 'a', issuedBy: 'raw', command: { kind: 'takeoff', altitude: 1e6 } }, /^AgentCommand: command\.altitude: /],
  ['RemoveAgent', { id: 'a', reason: 'bored' }, /^AgentRemoved: reason: /],
  ['PublishNoFlyZone', { id: 'z', area: zoneArea, floor: 500, ceiling: 100, active: true }, 'NoFlyZone: ceiling: ceiling must be above floor'],
  ['PublishNoFlyZone', { id: 'z', area: { ...zoneArea, radius: -5 }, active: true }, /^NoFlyZone: area\.radius: /],
  ['PublishSarOperation', { id: 's', name: 'x', area: { kind: 'polygon', points: [{ lat: 1, lon: 2 }] }, status: 'active' }, /^SarOperation: area\.points: /],
  ['PublishSarOperation', { id: 's', name: 'x', area: zoneArea, status: 'active', coverage: 2 }, /^SarOperation: coverage: /],
  ['PublishConvoyPlan', { ...plan, route: [[0, 0, 0]] }, /^ConvoyPlan: route: /],
  ['PublishConvoyPlan', { ...plan, params: { ...plan.params, sigma: 0 } }, /^ConvoyPlan: params\.sigma: /],
];

describe('validation', () => {
  let hub: RunningHub;
  let watcher: CamClient;
  const seen: [TopicName, unknown][] = [];
  let raw: RawCamSocket;

  beforeAll(async () => {
    hub = await startCamHub();
    watcher = await connect(hub, 'watcher');
    for (const topic of Object.keys(TOPICS) as TopicName[]) watcher.on(topic, (p) => seen.push([topic, p]));
    await watcher.subscribe({ topics: Object.keys(TOPICS) as TopicName[] });
    raw = await RawCamSocket.open(hub);
  });
  afterAll(async () => {
    raw.close();
    await watcher.close();
    await hub.close();
  });

  it('refuses every method before Hello, naming Hello', async () => {
    for (const method of HUB_METHOD_NAMES.filter((m) => m !== 'Hello')) {
      const args = HUB_METHODS[method].argument === null ? [] : [{ topics: ['AgentState'] }];
      const reply = await raw.invoke(method, ...args);
      expect(reply.error, method).toBe(`${method}: call Hello({ protocolVersion, ownerId, ownerKind }) first`);
    }
  });

  it('registers exactly the methods of HUB_METHODS, each with the argument count of the map', async () => {
    raw.sendRaw({ type: 1, invocationId: 'unknown-1', target: 'PublishWeather', arguments: [{}] });
    // The SignalR layer words these two; only what they must say is checked.
    expect((await raw.completion('unknown-1')).error).toMatch(/PublishWeather/);
    for (const method of HUB_METHOD_NAMES) {
      const expects = HUB_METHODS[method].argument === null ? 0 : 1;
      const reply = await raw.invoke(method, 'one', 'two');
      expect(reply.error, method).toMatch(new RegExp(`${method}.*\\b2\\b.*\\b${expects}\\b`));
    }
  });

  it('refuses a Hello of another protocol version with a clear message', async () => {
    const reply = await raw.invoke('Hello', { protocolVersion: 99, ownerId: 'raw', ownerKind: 'external' });
    expect(reply.error).toBe(
      'Hello: protocolVersion: this hub speaks CAM protocol version 1, the client sent 99; use a client of the same protocol version',
    );
  });

  it.each(CASES)('%s refuses %j', async (method, argument, expected) => {
    if (method !== 'Hello') {
      const hello = await raw.invoke('Hello', { protocolVersion: 1, ownerId: 'raw', ownerKind: 'external' });
      expect(hello.error).toBeUndefined();
    }
    if (method === 'PublishStates' || method === 'PublishState' || method === 'RemoveAgent' || method === 'SendCommand') {
      // Give the raw client agents of its own, so only validation can refuse.
      for (const id of ['a', 'b', 'ok']) {
        await raw.invoke('Announce', { ...announcement(id, 'raw', 'external') });
      }
    }
    const reply = argument === undefined ? await raw.invoke(method) : await raw.invoke(method, argument);
    if (typeof expected === 'string') expect(reply.error).toBe(expected);
    else expect(reply.error).toMatch(expected);
  });

  it('nothing invalid reached the watcher (only the raw client announcements did)', async () => {
    // A round trip through the hub orders everything sent before it.
    await watcher.getSnapshot();
    const notAnnouncements = seen.filter(([topic]) => topic !== 'AgentAnnouncement');
    expect(notAnnouncements).toEqual([]);
    const ids = new Set(seen.map(([, p]) => (p as { id: string }).id));
    expect([...ids].sort()).toEqual(['a', 'b', 'ok']);
  });

  it('the client checks outgoing messages and throws before sending', async () => {
    expect(() => watcher.publishStates([{ ...state('w', 1), position: [Number.NaN, 0, 0] }])).toThrow(/^AgentState: position\.0: /);
    await expect(watcher.sendCommand({ agentId: 'w', issuedBy: 'watcher', command: { kind: 'hold', position: [0, 0, Infinity] } })).rejects.toThrow(
      /^AgentCommand: command\.position\.2: /,
    );
    await expect(
      // @ts-expect-error an invalid topic on purpose
      watcher.subscribe({ topics: ['Gossip'] }),
    ).rejects.toThrow(/^Subscription: topics\.0: /);
  });
});
