import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { PROTOCOL_VERSION, StateFrameDecoder, type AgentState, type Region } from '@cam/protocol';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, RawCamSocket, startCamHub, until } from './helpers';

// Paced region subscriptions (Subscription.paced) on a real hub over real sockets: a subscriber that
// does not say StatesReceived gets one message and then nothing, however much is published, while an
// unpaced one next to it gets every round; its word brings the newest state of every agent at once.
// @cam/client says it by itself after each message. And the subscriptions that cannot be paced.

const BOX: Region = { kind: 'box', min: [0, 0, 0], max: [3_000, 3_000, 400] };
const IDS = Array.from({ length: 12 }, (_, i) => `pace-${i}`);

let hub: RunningHub;
let pub: CamClient;
const clients: CamClient[] = [];
const raws: RawCamSocket[] = [];

beforeAll(async () => {
  hub = await startCamHub();
  pub = await connect(hub, 'pace-pub', 'tab');
  clients.push(pub);
  for (const id of IDS) await pub.announce(announcement(id, 'pace-pub'));
});
afterAll(async () => {
  for (const r of raws) r.close();
  for (const c of clients) await c.close().catch(() => undefined);
  await hub.close();
});

function round(seq: number): AgentState[] {
  const states = IDS.map((id, i): AgentState => ({ id, seq, t: seq * 0.1, position: [200 + i * 200, 500, 100], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' }));
  pub.publishStates(states);
  return states;
}

/** A raw JSON socket that said Hello and subscribed with `subscription`; answers the Subscribe's completion. */
async function rawSubscriber(ownerId: string, subscription: Record<string, unknown>): Promise<{ raw: RawCamSocket; completion: { error?: string; result?: unknown } }> {
  const raw = await RawCamSocket.open(hub);
  raws.push(raw);
  const hello = await raw.invoke('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId, ownerKind: 'external' });
  expect(hello.error).toBeUndefined();
  return { raw, completion: await raw.invoke('Subscribe', subscription) };
}

/** Seqs by handle of every AgentStateFrame the raw socket got (JSON: the frame as base64). */
function rawFrames(raw: RawCamSocket): number[][] {
  const d = new StateFrameDecoder();
  return raw.received
    .filter((m) => m.target === 'AgentStateFrame')
    .map((m) => {
      const n = d.decode(Buffer.from((m.arguments as [{ frame: string }])[0].frame, 'base64'));
      return Array.from(d.seq.subarray(0, n));
    });
}

describe('paced region subscriptions over a real hub', () => {
  it('wait for StatesReceived, then bring the newest state of each agent; @cam/client answers by itself', async () => {
    const { raw, completion } = await rawSubscriber('pace-raw', { topics: ['AgentState'], encoding: 'compact', region: BOX, paced: true });
    expect(completion.error).toBeUndefined();
    const free = await connect(hub, 'pace-free', 'external', { protocol: 'messagepack' });
    const auto = await connect(hub, 'pace-auto', 'external', { protocol: 'messagepack' });
    clients.push(free, auto);
    const newest = (client: CamClient) => {
      const seen = new Map<string, number>();
      client.onStateFrame((f) => {
        for (let i = 0; i < f.count; i++) seen.set(f.idOf(i)!, f.seq[i]);
      });
      return seen;
    };
    const seenFree = newest(free);
    const seenAuto = newest(auto);
    let autoFrames = 0;
    auto.onStateFrame(() => autoFrames++);
    await free.subscribe({ topics: ['AgentState'], encoding: 'compact', region: BOX });
    await auto.subscribe({ topics: ['AgentState'], encoding: 'compact', region: BOX, paced: true });

    round(1);
    await raw.calls('AgentStateFrame', 1);
    // Rounds 2..5, each awaited at the unpaced subscriber: the hub flushed them to every subscriber it would send to.
    for (let seq = 2; seq <= 5; seq++) {
      round(seq);
      await until(() => seenFree.get(IDS[IDS.length - 1]) === seq, 5_000, `round ${seq} at the unpaced subscriber`);
    }
    // Messages on one connection arrive in order: a frame sent before this completion would be here.
    await raw.invoke('Time');
    expect(rawFrames(raw)).toHaveLength(1);
    expect(rawFrames(raw)[0].every((s) => s === 1)).toBe(true);

    raw.send('StatesReceived');
    await raw.calls('AgentStateFrame', 2);
    const second = rawFrames(raw)[1];
    expect(second).toHaveLength(IDS.length);
    expect(second.every((s) => s === 5)).toBe(true);

    // The client that answers by itself got every agent's newest state, in more than one message.
    await until(() => IDS.every((id) => seenAuto.get(id) === 5), 5_000, 'the paced @cam/client subscriber up to date');
    expect(autoFrames).toBeGreaterThan(1);
  });

  it('refuses paced states one message each, and ignores a StatesReceived nothing waits for', async () => {
    const { raw, completion } = await rawSubscriber('pace-bad', { topics: ['AgentState'], region: BOX, paced: true });
    expect(completion.error).toContain("Subscription: paced: needs encoding 'compact' or batched: true");
    raw.send('StatesReceived');
    raw.send('StatesReceived');
    // The connection carries on: a batched paced subscription is fine, and its first batch comes.
    const again = await raw.invoke('Subscribe', { topics: ['AgentState'], batched: true, region: BOX, paced: true });
    expect(again.error).toBeUndefined();
    round(9);
    const batches = await raw.calls('AgentStateBatch', 1);
    expect((batches[0].arguments as [{ states: AgentState[] }])[0].states.map((s) => s.seq)).toContain(9);
  });
});
