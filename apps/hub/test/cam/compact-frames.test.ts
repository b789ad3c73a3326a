import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { CamClient, StateFrame } from '@cam/client';
import type { AgentState } from '@cam/protocol';
import type { RunningHub } from '../../src/server';
import { announcement, connect, startCamHub, until } from './helpers';

// A real hub on a socket, clients over the official @microsoft/signalr client (through @cam/client):
// a MessagePack subscriber with encoding 'compact' gets AgentStateFrame bins it decodes into typed
// arrays, a JSON one gets the same frames as base64, and a JSON subscriber of AgentStateBatch gets
// exactly what it got before compact frames existed.

let hub: RunningHub;
const clients: CamClient[] = [];

beforeAll(async () => {
  hub = await startCamHub();
});
afterAll(async () => {
  for (const c of clients) await c.close().catch(() => undefined);
  await hub.close();
});

interface Seen {
  states: Map<string, { seq: number; position: number[]; mode: string }>;
  frames: number;
}

function watch(client: CamClient): Seen {
  const seen: Seen = { states: new Map(), frames: 0 };
  client.onStateFrame((f: StateFrame) => {
    seen.frames++;
    for (let i = 0; i < f.count; i++) {
      const id = f.idOf(i);
      if (!id) throw new Error(`unknown handle ${f.handle[i]}`);
      seen.states.set(id, { seq: f.seq[i], position: [f.position[3 * i], f.position[3 * i + 1], f.position[3 * i + 2]], mode: f.modeOf(i) });
    }
  });
  return seen;
}

describe('compact state frames over a real hub', () => {
  it('reach MessagePack and JSON compact subscribers decoded, while JSON batch subscribers are unchanged', async () => {
    const pub = await connect(hub, 'frames-pub', 'tab');
    clients.push(pub);
    const ids = Array.from({ length: 50 }, (_, i) => `fr-${i}`);
    for (const id of ids) await pub.announce(announcement(id, 'frames-pub'));

    const msgpack = await connect(hub, 'frames-msgpack', 'external', { protocol: 'messagepack' });
    const base64 = await connect(hub, 'frames-json', 'external');
    const json = await connect(hub, 'frames-batch', 'external');
    clients.push(msgpack, base64, json);
    const seenPack = watch(msgpack);
    const seenText = watch(base64);
    const batches: AgentState[][] = [];
    json.on('AgentStateBatch', (b) => batches.push(b.states));
    let jsonStates = 0;
    msgpack.on('AgentState', () => jsonStates++);
    msgpack.on('AgentStateBatch', () => jsonStates++);
    const snap = await msgpack.subscribe({ topics: ['AgentAnnouncement', 'AgentState'], encoding: 'compact' });
    expect(snap.handleSpace).toBeGreaterThan(0);
    expect(snap.agents.every((a) => typeof a.handle === 'number')).toBe(true);
    await base64.subscribe({ topics: ['AgentAnnouncement', 'AgentState'], encoding: 'compact' });
    await json.subscribe({ topics: ['AgentState'], batched: true });

    const last: AgentState[] = ids.map((id, i) => ({ id, seq: 7, t: 0.7, position: [20_000 - i * 0.37, -19_000.5 + i, 120.25], velocity: [12.5, -3, 0.5], attitude: [0, 0.05, 1.2], mode: 'waypoint' }));
    pub.publishStates(last);
    await until(() => seenPack.states.get('fr-49')?.seq === 7 && seenText.states.get('fr-49')?.seq === 7 && batches.length > 0, 10_000, 'compact frames');

    for (const s of last) {
      for (const seen of [seenPack, seenText]) {
        const got = seen.states.get(s.id)!;
        expect(got.seq).toBe(7);
        for (let k = 0; k < 3; k++) expect(Math.abs(got.position[k] - s.position[k])).toBeLessThanOrEqual(0.001);
      }
    }
    expect(jsonStates).toBe(0);
    expect(batches.flat()).toEqual(last);
    // An agent announced after the subscription is named in its announcement: its frame decodes too.
    await pub.announce(announcement('fr-late', 'frames-pub'));
    pub.publishStates([{ ...last[0], id: 'fr-late', seq: 1 }]);
    await until(() => seenPack.states.get('fr-late')?.seq === 1, 5_000, 'late agent frame');
  });
});
