import { describe, expect, it } from 'vitest';
import * as zstd from '@foxglove/wasm-zstd';
import { McapWriter, type IWritable } from '@mcap/core';
import type { AgentAnnouncement, AgentState, ConvoyPlan, NoFlyZone } from '@cam/protocol';
import { loadRecording } from '../src/replay/recording';
import { ReplayPlayer } from '../src/replay/player';
import { indexAt, stateAt } from '../src/replay/timeline';

// The browser's recording reader against a file written the way the recorder writes (one channel
// per topic, json messages, zstd chunks), built here in memory.

class MemoryWritable implements IWritable {
  readonly parts: Uint8Array[] = [];
  private size = 0n;
  async write(buffer: Uint8Array): Promise<void> {
    this.parts.push(buffer.slice());
    this.size += BigInt(buffer.byteLength);
  }
  position(): bigint {
    return this.size;
  }
  bytes(): Uint8Array {
    const out = new Uint8Array(Number(this.size));
    let o = 0;
    for (const p of this.parts) (out.set(p, o), (o += p.byteLength));
    return out;
  }
}

const enc = new TextEncoder();
const state = (id: string, seq: number, x: number, vx = 10): AgentState => ({ id, seq, t: seq * 0.1, position: [x, 0, 50], velocity: [vx, 0, 0], attitude: [0, 0, 0], mode: 'waypoint' });
const ann = (s: AgentState): AgentAnnouncement => ({ id: s.id, type: 'vtol', ownerId: 'svc', ownerKind: 'service', name: s.id, state: s });

async function recording(compress: boolean): Promise<Uint8Array> {
  await zstd.isLoaded;
  const out = new MemoryWritable();
  const w = new McapWriter({ writable: out, chunkSize: 256, ...(compress ? { compressChunk: (data: Uint8Array) => ({ compression: 'zstd', compressedData: zstd.compress(data, 3) }) } : {}) });
  await w.start({ profile: 'cam', library: 'test' });
  const channels = new Map<string, number>();
  const channel = async (topic: string) => {
    if (!channels.has(topic)) {
      const schemaId = await w.registerSchema({ name: topic, encoding: 'jsonschema', data: enc.encode('{}') });
      channels.set(topic, await w.registerChannel({ topic, schemaId, messageEncoding: 'json', metadata: new Map() }));
    }
    return channels.get(topic)!;
  };
  let seq = 0;
  const add = async (topic: string, t: number, value: unknown) =>
    w.addMessage({ channelId: await channel(topic), sequence: seq++, logTime: BigInt(Math.round(t * 1e9)), publishTime: 0n, data: enc.encode(JSON.stringify(value)) });
  const plan: ConvoyPlan = { id: 'c1', leaderId: 'a', members: ['a', 'b'], route: [[0, 0, 50], [1000, 0, 50]], status: 'active', revision: 1 } as unknown as ConvoyPlan;
  await add('ConvoyPlan', 0, plan);
  await add('AgentAnnouncement', 0, ann(state('a', 0, 0)));
  await add('AgentAnnouncement', 0, ann(state('b', 0, 30)));
  for (let k = 1; k <= 20; k++) {
    await add('AgentState', k * 0.1, state('a', k, k)); // 10 m/s
    await add('AgentState', k * 0.1, state('b', k, 30 + 2 * k)); // 20 m/s: the pair spreads
  }
  const zone = { id: 'z1', shape: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 100 }, floor: 0, ceiling: 400, active: true } as unknown as NoFlyZone;
  await add('NoFlyZone', 1.0, zone);
  await add('AgentRemoved', 1.55, { id: 'b', reason: 'removed' });
  await w.addAttachment({ name: 'report.json', mediaType: 'application/json', logTime: 0n, createTime: 0n, data: enc.encode('{"ok":true}') });
  await w.end();
  return out.bytes();
}

describe('loadRecording', () => {
  it('reads zstd and uncompressed files alike: agents, world messages, the state grid, the report', async () => {
    for (const compress of [true, false]) {
      const rec = await loadRecording(await recording(compress));
      expect(rec.agents.size).toBe(2);
      expect(rec.agents.get('a')!.times).toHaveLength(21);
      expect(rec.agents.get('b')!.removedAt).toBeCloseTo(1.55, 9);
      expect(rec.world.map((m) => m.topic)).toEqual(['ConvoyPlan', 'NoFlyZone']);
      expect(rec.stateTimes).toHaveLength(21);
      expect(rec.duration).toBeCloseTo(2, 9);
      expect(rec.report).toEqual({ ok: true });
    }
  });

  it('rejects bytes that are not MCAP with a clear error', async () => {
    await expect(loadRecording(enc.encode('not a recording'))).rejects.toThrow(/recording: not a readable MCAP file/);
  });
});

describe('timeline', () => {
  it('finds the last time at or before t', () => {
    expect(indexAt([0, 1, 2], -0.1)).toBe(-1);
    expect(indexAt([0, 1, 2], 1)).toBe(1);
    expect(indexAt([0, 1, 2], 1.99)).toBe(1);
    expect(indexAt([0, 1, 2], 5)).toBe(2);
  });

  it('interpolates between bracketing states, holds the last and hides removed agents', async () => {
    const rec = await loadRecording(await recording(true));
    expect(stateAt(rec.agents.get('a')!, 0.55)!.position[0]).toBeCloseTo(5.5, 9);
    expect(stateAt(rec.agents.get('a')!, 9)!.position[0]).toBe(20);
    expect(stateAt(rec.agents.get('b')!, 1.5)!.position[0]).toBeCloseTo(60, 9);
    expect(stateAt(rec.agents.get('b')!, 1.6)).toBeUndefined();
  });
});

describe('ReplayPlayer', () => {
  it('puts the recording at the clock into its store and world, and computes the convoy series', async () => {
    const player = new ReplayPlayer(await loadRecording(await recording(true)));
    player.seek(0.95);
    expect(player.agents().find((a) => a.id === 'a')!.position[0]).toBeCloseTo(9.5, 9);
    expect(player.world.zones.size).toBe(0);
    player.seek(1.2);
    expect(player.world.zones.has('z1')).toBe(true);
    expect(player.world.convoys.get('c1')!.members).toEqual(['a', 'b']);
    player.seek(1.8);
    expect(player.agents().map((a) => a.id)).toEqual(['a']);
    player.seek(0.3);
    expect(player.world.zones.size).toBe(0);
    expect(player.agents().map((a) => a.id).sort()).toEqual(['a', 'b']);
    // Cohesion = the pair's distance, 30 + k metres at t = k / 10, while both are in the world.
    const [xs, ys] = player.metrics.get('cohesion', 'c1')!.arrays();
    expect(xs[0]).toBeCloseTo(0, 9);
    expect(ys[10]).toBeCloseTo(40, 9);
    expect(xs).toHaveLength(21);
    expect(ys[20]).toBe(0); // one member left, as the report counts it
    expect(player.metrics.get('minSeparation', 'c1')!.length).toBe(16);
    expect(() => player.seek(Number.NaN)).toThrow(/replay.seek: time: must be seconds from 0 to 2.00/);
    expect(() => player.setSpeed(0)).toThrow(/replay.speed: must be a factor from 0.1 to 64, got 0/);
  });

  it('advances with play at its speed and stops at the end', async () => {
    const player = new ReplayPlayer(await loadRecording(await recording(true)));
    player.setSpeed(4);
    player.play();
    player.tick(1000);
    player.tick(1250); // 0.25 s of wall time at 4x
    expect(player.time).toBeCloseTo(1, 9);
    player.tick(2000);
    expect(player.time).toBe(2);
    expect(player.playing).toBe(false);
  });
});
