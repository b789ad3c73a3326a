// Recording overhead and replay speed. The Oracle Park demo with 1,000 extra traffic agents, first 60 s,
// headless: without a recorder (the baseline) and with `--record` (MCAP, zstd chunks), medians of N runs each,
// the ratio of wall times, and the file's size per agent-second. Then that recording replayed into a hub on
// loopback as fast as it goes (states per second), next to a baseline that publishes the same states straight
// from memory through the same client in the same per-tick turns (the cost of reading the file and pacing).
//   npm run bench -- record        (or: node --import tsx bench/record.ts [--runs N] [--duration S])
import { mkdtempSync, rmSync, statSync } from 'node:fs';
import { mkdirSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { setImmediate as turn } from 'node:timers/promises';
import { fileURLToPath } from 'node:url';
import { CamClient } from '@cam/client';
import type { AgentState } from '@cam/protocol';
import { loadScenario, runScenario, type Scenario } from '@cam/services';
import { startHub } from '../apps/hub/src/server';
import { recordRun } from '../packages/services/src/record/headless';
import { openRecording } from '../packages/services/src/record/reader';
import { replay } from '../packages/services/src/replay/replay';
import { median } from './lib/stats';

const arg = (name: string, fallback: number) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? Number(process.argv[i + 1]) : fallback;
};
const runs = Math.max(1, arg('runs', 3));
const duration = Math.max(5, arg('duration', 60));
const EXTRA = 1_000;

const demo = await loadScenario(fileURLToPath(new URL('../scenarios/oracle-park-sar.json', import.meta.url)));
const scenario: Scenario = {
  ...demo,
  duration,
  traffic: { count: EXTRA, type: 'quadrotor', radius: 4_000, center: [0, 0, 0], altitude: [100, 250], waypoints: 4 },
};
const dir = mkdtempSync(join(tmpdir(), 'cam-bench-record-'));
const file = join(dir, 'run.mcap');

runScenario(scenario); // warm-up, not measured
const plain: number[] = [];
const recorded: number[] = [];
let agents = 0;
let messages = 0;
for (let i = 0; i < runs; i++) {
  // Alternate, so that a change of machine load touches both columns alike.
  const t0 = performance.now();
  agents = runScenario(scenario).report.agents;
  plain.push((performance.now() - t0) / 1000);
  const t1 = performance.now();
  const r = await recordRun(scenario, file);
  recorded.push((performance.now() - t1) / 1000);
  messages = r.stats.messages;
  process.stderr.write(`  run ${i + 1}/${runs}: ${plain.at(-1)!.toFixed(2)} s plain, ${recorded.at(-1)!.toFixed(2)} s recording\n`);
}
const bytes = statSync(file).size;
const agentSeconds = agents * duration;

// Replay into a hub, as fast as it goes, against the same states published from memory.
const hub = await startHub({ port: 0, host: '127.0.0.1' });
const url = `${hub.url}/hub`;
const rec = await openRecording(file);
const ticks: AgentState[][] = [];
let lastT = -1;
for await (const m of rec.messages({ topics: ['AgentState'] })) {
  if (m.topic !== 'AgentState') continue;
  if (m.value.t !== lastT) ticks.push([]);
  lastT = m.value.t;
  ticks.at(-1)!.push(m.value);
}
await rec.close();
const states = ticks.reduce((n, t) => n + t.length, 0);

async function fromMemory(round: number): Promise<number> {
  const client = await CamClient.connect({ url, ownerId: `bench-mem-${round}`, ownerKind: 'replay' });
  const epochs = new Map<string, number>();
  for (const s of ticks[0]) epochs.set(s.id, (await client.announce({ id: s.id, type: 'quadrotor', ownerId: `bench-mem-${round}`, ownerKind: 'replay', name: s.id, state: s })).epoch);
  const t0 = performance.now();
  for (const tick of ticks) {
    for (const s of tick) if (epochs.has(s.id)) client.publishState({ ...s, epoch: epochs.get(s.id)! });
    await turn();
  }
  await client.hubTime(); // everything before it has reached the hub
  const wall = (performance.now() - t0) / 1000;
  for (const id of epochs.keys()) await client.removeAgent({ id, reason: 'removed' });
  await client.close();
  return states / wall;
}

const memRates: number[] = [];
const replayRates: number[] = [];
for (let i = 0; i < runs; i++) {
  memRates.push(await fromMemory(i));
  const stats = await replay({ url, path: file, speed: 10_000, ownerId: `bench-replay-${i}` });
  replayRates.push(stats.states / stats.wallSeconds);
  process.stderr.write(`  replay ${i + 1}/${runs}: ${replayRates.at(-1)!.toFixed(0)} states/s (from memory ${memRates.at(-1)!.toFixed(0)})\n`);
}
await hub.close();
rmSync(dir, { recursive: true, force: true });

const mp = median(plain);
const mr = median(recorded);
console.log(`record: "${demo.name}" + ${EXTRA} traffic agents (${agents} agents), ${duration} s simulated, median of ${runs} runs`);
console.log('                         | median wall s | x real time | ratio vs plain');
console.log(`headless, no recorder    | ${mp.toFixed(3).padStart(13)} | ${(duration / mp).toFixed(1).padStart(11)} | ${(1).toFixed(3).padStart(14)}`);
console.log(`headless, --record       | ${mr.toFixed(3).padStart(13)} | ${(duration / mr).toFixed(1).padStart(11)} | ${(mr / mp).toFixed(3).padStart(14)}`);
console.log(`file: ${(bytes / 1e6).toFixed(2)} MB, ${messages} messages, ${(bytes / agentSeconds).toFixed(1)} bytes per agent-second (${(bytes / messages).toFixed(1)} bytes per message)`);
console.log(`replay into a hub (${states} states): median ${median(replayRates).toFixed(0)} states/s; same states from memory: ${median(memRates).toFixed(0)} states/s; ratio ${(median(replayRates) / median(memRates)).toFixed(3)}`);
const out = fileURLToPath(new URL('./results/', import.meta.url));
mkdirSync(out, { recursive: true });
writeFileSync(`${out}record.json`, `${JSON.stringify({ agents, duration, runs, plain, recorded, bytes, messages, bytesPerAgentSecond: bytes / agentSeconds, replayRates, memRates }, null, 2)}\n`);
