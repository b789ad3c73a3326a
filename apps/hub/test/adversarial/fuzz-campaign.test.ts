// The seeded fuzz campaign over every CAM hub method, against a real hub on real sockets (see
// support/campaign.ts for the invariants). CI runs a bounded number of frames with pinned seeds;
// `npm run bench -- fuzz` runs 100,000. A seed that ever fails is pinned below as a named test.
import { HUB_METHOD_NAMES, PROTOCOL_VERSION } from '@cam/protocol';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { startHub, type RunningHub } from '../../src/server';
import { RawClient } from '../raw/raw-client';
import { runCampaign, type CampaignReport } from './support/campaign';

/** 4 seeds x 500 frames: 2,000 frames a run. */
const SEEDS = [101, 202, 303, 404];
const FRAMES_PER_SEED = 500;

let hub: RunningHub;
const reports: CampaignReport[] = [];

beforeAll(async () => {
  hub = await startHub({ port: 0, host: '127.0.0.1' });
});

afterAll(async () => {
  await hub?.close();
});

/** The report without its long lists, for a failure's message. */
function summary(report: CampaignReport): string {
  const { canaryRoundTripsMs, callsByTarget, errorsByKind, ...rest } = report;
  return JSON.stringify({ ...rest, canaryCalls: canaryRoundTripsMs.length, errorKinds: Object.keys(errorsByKind).length });
}

describe('the fuzz campaign over every hub method', () => {
  for (const seed of SEEDS) {
    it(`seed ${seed}: ${FRAMES_PER_SEED} frames, every invocation answered once, the canaries served and kept`, async () => {
      const report = await runCampaign({ url: hub.url, seed, frames: FRAMES_PER_SEED });
      reports.push(report);
      expect(report.violations, summary(report)).toEqual([]);
      expect(report.frames).toBe(FRAMES_PER_SEED);
      // the answers counted are those of connections the fuzz did not drop itself
      expect(report.answers).toBeGreaterThan(report.invocations * 0.5);
      expect(report.canaryRoundTripsMs.length).toBeGreaterThan(10);
      // the mix reaches past the schemas: some calls are accepted, many refused
      expect(report.results).toBeGreaterThan(0);
      expect(report.answers - report.results).toBeGreaterThan(0);
    }, 90_000);
  }

  it('covered every hub method, unknown methods, both protocols, sends, drops and reconnects', () => {
    expect(reports.length, 'the seeds above ran first').toBe(SEEDS.length);
    const targets = new Set(reports.flatMap((r) => Object.keys(r.callsByTarget)));
    for (const method of HUB_METHOD_NAMES) expect(targets, method).toContain(method);
    expect([...targets].some((t) => !(HUB_METHOD_NAMES as readonly string[]).includes(t)), 'an unknown method').toBe(true);
    const sum = (f: (r: CampaignReport) => number) => reports.reduce((n, r) => n + f(r), 0);
    expect(sum((r) => r.callsByProtocol.json)).toBeGreaterThan(0);
    expect(sum((r) => r.callsByProtocol.messagepack)).toBeGreaterThan(0);
    expect(sum((r) => r.sends)).toBeGreaterThan(0);
    expect(sum((r) => r.drops)).toBeGreaterThan(0);
    expect(sum((r) => r.connects)).toBeGreaterThan(SEEDS.length * 4);
  });

  it('the hub still answers /healthz and a new client after the campaign', async () => {
    const health = await fetch(`${hub.url}/healthz`, { signal: AbortSignal.timeout(5_000) });
    expect(health.status).toBe(200);
    const c = await RawClient.connect(hub.url, 'json', { path: '/hub' });
    const hello = await c.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId: 'after-fuzz', ownerKind: 'tab' }]);
    expect(hello.error).toBeUndefined();
    await c.close();
  });
});

describe('pinned hostile frames', () => {
  /** One invocation's outcome: its Completion, or the Close the hub sent instead. */
  async function answerTo(c: RawClient, id: string): Promise<{ error?: string; closed: boolean }> {
    const m = await c.next((x) => (x.type === 3 && x.invocationId === id) || x.type === 7, 10_000, `the answer to ${id}`);
    return { ...(m.error !== undefined ? { error: String(m.error) } : {}), closed: m.type === 7 };
  }

  it('JSON nested 10,000 deep in an argument is refused with a clear error, not a stack overflow', async () => {
    const c = await RawClient.connect(hub.url, 'json', { path: '/hub' });
    const depth = 10_000;
    c.send(`{"type":1,"invocationId":"deep","target":"Announce","arguments":[{"id":${'['.repeat(depth)}${']'.repeat(depth)}}]}\x1e`);
    const answer = await answerTo(c, 'deep');
    expect(typeof answer.error).toBe('string');
    expect(answer.error).not.toMatch(/call stack|unexpected error/i);
    await c.close();
  });

  // Seeds that failed while the campaign was written, pinned with the contract they showed. Both
  // were the fuzz's own mistaken idea of validity, not the hub's: its oracle now follows these.
  it('seed 1 (2,000 frames): a null optional field is read as absent (Hello name: null is accepted)', async () => {
    const c = await RawClient.connect(hub.url, 'json', { path: '/hub' });
    const hello = await c.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId: 'null-name', ownerKind: 'tab', name: null }]);
    expect(hello.error).toBeUndefined();
    await c.close();
  });

  it('seed 1 (500 frames): hub method names match case-insensitively (GETSNAPSHOT is GetSnapshot)', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack', { path: '/hub' });
    await c.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId: 'upper-case', ownerKind: 'tab' }]);
    const snap = await c.invoke('GETSNAPSHOT', []);
    expect(snap.error).toBeUndefined();
    expect(Array.isArray((snap.result as { agents?: unknown }).agents)).toBe(true);
    await c.close();
  });

  it('an invocation the hub drops with its connection mid-flight costs nobody else an answer', async () => {
    const doomed = await RawClient.connect(hub.url, 'json', { path: '/hub' });
    const other = await RawClient.connect(hub.url, 'json', { path: '/hub' });
    await other.invoke('Hello', [{ protocolVersion: PROTOCOL_VERSION, ownerId: 'other', ownerKind: 'tab' }]);
    for (let i = 0; i < 20; i++) doomed.send(`{"type":1,"invocationId":"g${i}","target":"GetSnapshot","arguments":[]}\x1e`);
    doomed.ws.terminate();
    const answers = await Promise.all(Array.from({ length: 5 }, () => other.invoke('Time', [])));
    for (const a of answers) expect(typeof a.result).toBe('number');
    await other.close();
  });
});
