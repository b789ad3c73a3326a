import { spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { PROTOCOL_VERSION, TOPICS, type AgentState, type TopicName } from '@cam/protocol';
import { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { recordRun, type RecordedRun, openRecording, type RecordedMessage, McapRecorder, topicSchemaText, loadScenario } from '@cam/services';
import { cam, waitForOutput } from './cam-process';
import { startCamHub } from '../cam/helpers';

// Recording in MCAP: the Oracle Park demo headless, read back with @mcap/core and with Python's reference reader
// (CRCs, JSON Schema validation); a live hub recorded by `cam record` as its own process, stopped by a signal.

const root = fileURLToPath(new URL('../../../../', import.meta.url));
const python = join(root, '.venv/bin/python');
const checker = fileURLToPath(new URL('../../../../packages/services/test/python/check_mcap.py', import.meta.url));
const dir = mkdtempSync(join(tmpdir(), 'cam-record-'));

async function readAll(path: string): Promise<RecordedMessage[]> {
  const rec = await openRecording(path);
  try {
    const out: RecordedMessage[] = [];
    for await (const m of rec.messages()) out.push(m);
    return out;
  } finally {
    await rec.close();
  }
}

describe('headless recording of the Oracle Park demo', () => {
  const file = join(dir, 'demo.mcap');
  const published = new Map<TopicName, string[]>();
  let run: RecordedRun;

  beforeAll(async () => {
    const scenario = await loadScenario(join(root, 'scenarios/oracle-park-sar.json'));
    run = await recordRun(scenario, file, {
      onPublish: (m) => {
        if (!published.has(m.topic)) published.set(m.topic, []);
        published.get(m.topic)!.push(JSON.stringify(m.value));
      },
    });
  }, 120_000);

  it('has one channel per published topic with its protocol JSON Schema, and the messages the run published, in order', async () => {
    const rec = await openRecording(file);
    try {
      const topics = [...rec.reader.channelsById.values()].map((c) => c.topic).sort();
      expect(topics).toEqual([...published.keys()].sort());
      expect(topics).toEqual(expect.arrayContaining(['AgentAnnouncement', 'AgentState', 'AgentCommand', 'ConvoyPlan', 'NoFlyZone', 'SarOperation']));
      for (const channel of rec.reader.channelsById.values()) {
        expect(channel.messageEncoding).toBe('json');
        const schema = rec.reader.schemasById.get(channel.schemaId)!;
        expect(schema.encoding).toBe('jsonschema');
        expect(new TextDecoder().decode(schema.data)).toBe(topicSchemaText(channel.topic as TopicName));
      }
      // Chunked and compressed.
      expect(rec.reader.chunkIndexes.length).toBeGreaterThan(1);
      expect(new Set(rec.reader.chunkIndexes.map((c) => c.compression))).toEqual(new Set(['zstd']));
      expect(rec.reader.header.profile).toBe('cam');
    } finally {
      await rec.close();
    }

    const messages = await readAll(file);
    const byTopic = new Map<TopicName, string[]>();
    let last = -1n;
    for (const m of messages) {
      expect(m.logTime >= last).toBe(true);
      last = m.logTime;
      if (!byTopic.has(m.topic)) byTopic.set(m.topic, []);
      byTopic.get(m.topic)!.push(JSON.stringify(m.value));
      const parsed = TOPICS[m.topic].safeParse(m.value);
      if (!parsed.success) throw new Error(`${m.topic} #${m.sequence}: ${parsed.error.message}`);
    }
    for (const [topic, values] of published) {
      expect(byTopic.get(topic)?.length, topic).toBe(values.length);
      expect(byTopic.get(topic), topic).toEqual(values);
    }
    expect(run.stats.messages).toBe(messages.length);
    // 10 agents at report.sampleHz (10 Hz) for 360 s.
    expect(byTopic.get('AgentState')!.length).toBe(10 * 10 * 360);
    // Log time is simulation time: a state's log time is its own t.
    const state = messages.find((m): m is Extract<RecordedMessage, { topic: 'AgentState' }> => m.topic === 'AgentState' && m.value.t > 100)!;
    expect(Number(state.logTime) / 1e9).toBeCloseTo(state.value.t, 6);
    expect(Number(last) / 1e9).toBeCloseTo(360, 6);
  });

  it('carries the scenario and the report as attachments and the run as metadata', async () => {
    const rec = await openRecording(file);
    try {
      expect(JSON.parse((await rec.attachment('report.json'))!)).toEqual(run.report);
      expect(JSON.parse((await rec.attachment('scenario.json'))!).name).toBe('Oracle Park search and rescue');
      expect(await rec.metadata('cam.run')).toMatchObject({ mode: 'headless', seed: '2026', duration: '360', protocolVersion: String(PROTOCOL_VERSION) });
    } finally {
      await rec.close();
    }
  });

  it("reads back in Python's mcap reader with CRC checks, every message valid against its channel's JSON Schema", () => {
    if (!existsSync(python)) throw new Error(`no ${python}: run scripts/ensure-deps.sh (it installs mcap and jsonschema)`);
    const r = spawnSync(python, [checker, file], { encoding: 'utf8', timeout: 120_000 });
    expect(r.stderr).toBe('');
    expect(r.status).toBe(0);
    const out = JSON.parse(r.stdout) as { counts: Record<string, number>; statisticsCounts: Record<string, number>; monotonic: boolean; invalid: string[]; compression: string[]; attachments: string[] };
    expect(out.invalid).toEqual([]);
    expect(out.monotonic).toBe(true);
    expect(out.compression).toEqual(['zstd']);
    expect(out.attachments.sort()).toEqual(['report.json', 'scenario.json']);
    for (const [topic, values] of published) {
      expect(out.counts[topic], topic).toBe(values.length);
      expect(out.statisticsCounts[topic], topic).toBe(values.length);
    }
  }, 120_000);
});

describe('the Python check', () => {
  it('finds a message that breaks its schema (so a pass means something)', async () => {
    if (!existsSync(python)) throw new Error(`no ${python}: run scripts/ensure-deps.sh`);
    const file = join(dir, 'bad.mcap');
    const rec = await McapRecorder.create(file);
    rec.add('NoFlyZone', { id: 'z', area: { kind: 'circle', center: { lat: 37.7, lon: -122.3 }, radius: 10 }, active: true }, 1n);
    rec.add('AgentState', { id: 'a', seq: -1, t: 0, position: [0, 0], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' }, 2n);
    await rec.close();
    const r = spawnSync(python, [checker, file], { encoding: 'utf8', timeout: 60_000 });
    expect(r.status).toBe(1);
    const out = JSON.parse(r.stdout) as { invalid: string[]; counts: Record<string, number> };
    expect(out.counts).toEqual({ NoFlyZone: 1, AgentState: 1 });
    expect(out.invalid).toHaveLength(1);
    expect(out.invalid[0]).toMatch(/^AgentState #0: /);
  }, 60_000);
});

describe('cam record against a live hub', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startCamHub();
  });
  afterAll(async () => {
    await hub?.close();
  });

  const state = (id: string, seq: number, x: number): AgentState => ({ id, seq, t: seq * 0.1, position: [x, 0, 50], velocity: [1, 0, 0], attitude: [0, 0, 0], mode: 'hold' });

  it.each(['SIGINT', 'SIGTERM'] as const)('records the world and what follows, and leaves a complete file on %s', async (signal) => {
    const file = join(dir, `live-${signal}.mcap`);
    const owner = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: `rec-owner-${signal}`, ownerKind: 'external' });
    const early = `early-${signal}`;
    const late = `late-${signal}`;
    await owner.announce({ id: early, type: 'quadrotor', ownerId: `rec-owner-${signal}`, ownerKind: 'external', name: early, state: state(early, 0, 0) });
    const proc = cam(['record', '--hub', hub.url, '--out', file]);
    const startedAt = Date.now();
    try {
      await waitForOutput(proc.stderr, /cam record: recording .* to /, proc.child, 30_000);
      // A watcher subscribed after the recorder sees everything after it, so when the watcher has the last
      // state the recorder (subscribed earlier, same hub) has had it delivered too; give the recorder that state.
      const watcher = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: `rec-watch-${signal}`, ownerKind: 'external' });
      const seen = new Promise<void>((resolve) => watcher.on('AgentState', (s) => s.id === late && s.seq === 20 && resolve()));
      await watcher.subscribe({ topics: ['AgentState'] });
      await owner.announce({ id: late, type: 'vtol', ownerId: `rec-owner-${signal}`, ownerKind: 'external', name: late, state: state(late, 0, 0) });
      for (let seq = 1; seq <= 20; seq++) owner.publishState(state(late, seq, seq));
      await owner.publishNoFlyZone({ id: `zone-${signal}`, area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 80 }, active: true });
      await Promise.race([seen, new Promise((_, reject) => setTimeout(() => reject(new Error('watcher saw no last state in 15 s')), 15_000))]);
      await watcher.close();
    } finally {
      proc.child.kill(signal);
    }
    expect(await proc.exited).toBe(0);
    expect(proc.stderr()).toMatch(/cam record: \d+ messages in /);
    await owner.close();

    const messages = await readAll(file);
    const announcements = messages.filter((m) => m.topic === 'AgentAnnouncement').map((m) => m.value.id);
    expect(announcements).toEqual(expect.arrayContaining([early, late]));
    const lateStates = messages.flatMap((m) => (m.topic === 'AgentState' && m.value.id === late ? [m.value.seq] : []));
    // The batcher keeps the newest state per agent, so some may coalesce, but order holds and the last arrives.
    expect(lateStates.at(-1)).toBe(20);
    expect([...lateStates].sort((a, b) => a - b)).toEqual(lateStates);
    expect(messages.some((m) => m.topic === 'NoFlyZone' && m.value.id === `zone-${signal}`)).toBe(true);
    let last = 0n;
    for (const m of messages) {
      expect(m.logTime >= last).toBe(true);
      last = m.logTime;
      expect(TOPICS[m.topic].safeParse(m.value).success).toBe(true);
    }
    // Hub time: within the wall-clock window of the test (same machine), give or take a second.
    expect(Number(messages[0].logTime / 1_000_000n)).toBeGreaterThan(startedAt - 1_000);
    expect(Number(last / 1_000_000n)).toBeLessThan(Date.now() + 1_000);
    const rec = await openRecording(file);
    expect(await rec.metadata('cam.run')).toMatchObject({ mode: 'live' });
    await rec.close();
    expect(statSync(file).size).toBeGreaterThan(0);
    if (existsSync(python)) {
      const r = spawnSync(python, [checker, file], { encoding: 'utf8', timeout: 60_000 });
      expect(r.status, r.stdout + r.stderr).toBe(0);
    }
    expect(readFileSync(file).subarray(0, 8)).toEqual(Buffer.from([0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a]));
  }, 90_000);
});
