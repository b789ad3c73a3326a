// Shared snapshots against a real hub over real sockets, with the official client on both hub
// protocols: callers that ask while a build waits share it (one build, byte-identical results); a
// change is in the next snapshot; Subscribe's snapshot is never older than the subscription. The hub's
// CAM clock is a test clock, so the pacing interval moves only when the test says.
import { decode, encode } from '@msgpack/msgpack';
import * as signalR from '@microsoft/signalr';
import { MessagePackHubProtocol } from '@microsoft/signalr-protocol-msgpack';
import { PROTOCOL_VERSION, type AgentState, type WorldSnapshot } from '@cam/protocol';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { CamClient } from '@cam/client';
import { ManualClock } from '../../src/signalr/clock';
import type { RunningHub } from '../../src/server';
import { announcement, connect, hubUrl, startCamHub, state, until, within } from '../cam/helpers';

const INTERVAL_MS = 200;
type Protocol = 'json' | 'messagepack';

/** An official client whose WebSocket keeps every frame it receives, as bytes. */
interface Caller {
  readonly connection: signalR.HubConnection;
  readonly protocol: Protocol;
  readonly frames: Buffer[];
}

async function officialCaller(hub: RunningHub, ownerId: string, protocol: Protocol): Promise<Caller> {
  const frames: Buffer[] = [];
  class Capturing extends WebSocket {
    constructor(url: string, protocols?: string | string[], options?: WebSocket.ClientOptions) {
      super(url, protocols, options);
      this.on('message', (data: Buffer | ArrayBuffer | Buffer[]) => {
        frames.push(Array.isArray(data) ? Buffer.concat(data) : Buffer.from(data as ArrayBuffer));
      });
    }
  }
  const builder = new signalR.HubConnectionBuilder()
    .withUrl(hubUrl(hub), webSocketOptions(Capturing))
    .configureLogging(signalR.LogLevel.None);
  if (protocol === 'messagepack') builder.withHubProtocol(new MessagePackHubProtocol());
  const connection = builder.build();
  await within(connection.start(), 10_000, `${ownerId} start`);
  await within(connection.invoke('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'tab' }), 10_000, `${ownerId} Hello`);
  return { connection, protocol, frames };
}

/** The hub messages in one WebSocket frame: JSON records, or MessagePack messages behind their VarInt length. */
function messagesOf(frame: Buffer, protocol: Protocol): Buffer[] {
  const out: Buffer[] = [];
  if (protocol === 'json') {
    let start = 0;
    for (let end = frame.indexOf(0x1e); end >= 0; end = frame.indexOf(0x1e, start)) {
      out.push(frame.subarray(start, end));
      start = end + 1;
    }
    return out;
  }
  let offset = 0;
  while (offset < frame.length) {
    let size = 0;
    let shift = 0;
    let byte: number;
    do {
      byte = frame[offset++];
      size += (byte & 0x7f) * 2 ** shift;
      shift += 7;
    } while (byte & 0x80);
    out.push(frame.subarray(offset, offset + size));
    offset += size;
  }
  return out;
}

/**
 * The bytes of the result of the Completion `invocationId` among the frames received: what follows the
 * per-caller head (type, invocation id) of the message, as the hub wrote it.
 */
function resultBytes(caller: Caller, invocationId: string): Buffer {
  for (const frame of caller.frames) {
    for (const m of messagesOf(frame, caller.protocol)) {
      if (caller.protocol === 'json') {
        const head = Buffer.from(`{"type":3,"invocationId":${JSON.stringify(invocationId)},"result":`);
        if (m.subarray(0, head.length).equals(head)) return m.subarray(head.length, m.length - 1);
      } else {
        const withNil = Buffer.from(encode([3, {}, invocationId, 3, null]));
        const head = withNil.subarray(0, withNil.length - 1);
        if (m.subarray(0, head.length).equals(head)) return m.subarray(head.length);
      }
    }
  }
  throw new Error(`no Completion '${invocationId}' received on the ${caller.protocol} caller`);
}

/** The official client numbers its invocations 0, 1, 2, ... per connection; the next one's id. */
function nextInvocationId(caller: Caller): string {
  return String((caller.connection as unknown as { _invocationId: number })._invocationId);
}


/** The official client's options with its (untyped, documented) WebSocket constructor option. */
function webSocketOptions(ctor: new (url: string, protocols?: string | string[], options?: WebSocket.ClientOptions) => WebSocket): signalR.IHttpConnectionOptions {
  const options: signalR.IHttpConnectionOptions & { WebSocket: unknown } = { transport: signalR.HttpTransportType.WebSockets, WebSocket: ctor };
  return options;
}

describe('shared snapshots', () => {
  let hub: RunningHub;
  let clock: ManualClock;
  let owner: CamClient;
  let callers: Caller[];

  const ids = Array.from({ length: 20 }, (_, i) => `shared-${i}`);

  /** Runs `calls` and moves the CAM clock by the interval whenever a caller waits for a paced build. */
  async function paced<T>(calls: Promise<T>[], expectWaiting?: number): Promise<T[]> {
    let done = false;
    const all = Promise.all(calls).finally(() => (done = true));
    if (expectWaiting !== undefined) await until(() => hub.cam.snapshots.waiting === expectWaiting, 5_000, `${expectWaiting} callers waiting`);
    while (!done) {
      await until(() => done || hub.cam.snapshots.waiting > 0, 5_000, 'the calls answered or waiting for a build');
      if (!done) clock.advance(INTERVAL_MS);
      await new Promise((resolve) => setImmediate(resolve));
    }
    return all;
  }

  beforeAll(async () => {
    clock = new ManualClock();
    hub = await startCamHub({ cam: { clock, snapshotIntervalMs: INTERVAL_MS } });
    owner = await connect(hub, 'shared-owner', 'tab');
    for (const id of ids) await owner.announce(announcement(id, 'shared-owner'));
    callers = [
      await officialCaller(hub, 'shared-json-1', 'json'),
      await officialCaller(hub, 'shared-json-2', 'json'),
      await officialCaller(hub, 'shared-mp-1', 'messagepack'),
      await officialCaller(hub, 'shared-mp-2', 'messagepack'),
    ];
  }, 60_000);

  afterAll(async () => {
    for (const c of callers ?? []) await c.connection.stop();
    await owner?.close();
    await hub?.close();
  });

  it('gives callers that ask within one interval one build: byte-identical results per protocol, equal values across them', async () => {
    // A first snapshot starts the interval.
    await paced([callers[0].connection.invoke('GetSnapshot')]);
    const before = hub.cam.snapshots.builds;
    const invocationIds = callers.map(nextInvocationId);
    const results = await paced(
      callers.map((c) => c.connection.invoke('GetSnapshot') as Promise<WorldSnapshot>),
      callers.length,
    );
    expect(hub.cam.snapshots.builds).toBe(before + 1);
    const bytes = callers.map((c, i) => resultBytes(c, invocationIds[i]));
    expect(bytes[0].length).toBeGreaterThan(1_000);
    expect(bytes[1].equals(bytes[0])).toBe(true);
    expect(bytes[3].equals(bytes[2])).toBe(true);
    // Each protocol's bytes decode to the same snapshot; the client's values agree across protocols.
    expect(decode(bytes[2])).toEqual(JSON.parse(bytes[0].toString('utf8')));
    expect(results[2]).toEqual(results[0]);
    expect(results[0].agents.map((a) => a.announcement.id).sort()).toEqual([...ids].sort());
  });

  it('shows a change in the next snapshot: a call after the change never gets a snapshot without it', async () => {
    const [first] = await paced([callers[1].connection.invoke('GetSnapshot') as Promise<WorldSnapshot>]);
    expect(first.agents.some((a) => a.announcement.id === 'shared-late')).toBe(false);
    await owner.announce(announcement('shared-late', 'shared-owner'));
    // Asked within the interval of the first: it waits for the next build, which has the change.
    const [json, mp] = await paced(
      [callers[0].connection.invoke('GetSnapshot') as Promise<WorldSnapshot>, callers[2].connection.invoke('GetSnapshot') as Promise<WorldSnapshot>],
      2,
    );
    for (const snap of [json, mp]) expect(snap.agents.some((a) => a.announcement.id === 'shared-late')).toBe(true);
    await owner.removeAgent({ id: 'shared-late', reason: 'removed' });
    const [after] = await paced([callers[3].connection.invoke('GetSnapshot') as Promise<WorldSnapshot>]);
    expect(after.agents.some((a) => a.announcement.id === 'shared-late')).toBe(false);
  });

  for (const [index, protocol] of [[1, 'json'], [3, 'messagepack']] as const) {
    it(`gives Subscribe (${protocol}) a snapshot no older than its subscription: live states never precede it`, async () => {
      const subscriber = callers[index];
      const agent = ids[index];
      // A snapshot is built (and would be reusable within the interval) ...
      await paced([callers[0].connection.invoke('GetSnapshot')]);
      // ... then the agent moves; the subscription must see this state, not the build before it.
      const seq = 100 + index;
      owner.publishStates([state(agent, seq, [seq, 1, 50])]);
      await until(async () => (await hub.cam.store.getAgent(agent))?.state.seq === seq, 5_000, `state ${seq} stored`);
      const live: AgentState[] = [];
      subscriber.connection.on('AgentState', (s: AgentState) => live.push(s));
      const [snapshot] = await paced([subscriber.connection.invoke('Subscribe', { topics: ['AgentState'] }) as Promise<WorldSnapshot>]);
      const seen = snapshot.agents.find((a) => a.announcement.id === agent)!;
      expect(seen.state.seq).toBe(seq);
      owner.publishStates([state(agent, seq + 1, [seq + 1, 1, 50])]);
      await until(() => live.some((s) => s.id === agent && s.seq === seq + 1), 5_000, 'the next state, live');
      for (const s of live.filter((x) => x.id === agent)) expect(s.seq).toBeGreaterThanOrEqual(seq);
      await subscriber.connection.invoke('Unsubscribe', { topics: ['AgentState'] });
      subscriber.connection.off('AgentState');
    });
  }
});
