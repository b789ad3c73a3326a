// Hand-over latency: a tab that owns N flying agents closes cleanly; how long until a subscriber has seen
// every agent change owner (OwnershipChanged), and until it has a state of every agent from the worker.
// Baseline, same run, same hub: how long one batch of N states from the tab takes to reach the subscriber.
// The hub runs in this process with hand-over on; the worker is its own process (started as the hub starts its own).
// Prints medians over the rounds and the ratio to the baseline; writes bench/results/handover.json.
import { spawn } from 'node:child_process';
import { mkdirSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { CamClient } from '@cam/client';
import type { AgentState } from '@cam/protocol';
import { startHub } from '../apps/hub/src/server';
import { workerProcessArgs } from '@cam/services/processes';

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const SIZES = [100, 1_000];
const ROUNDS = Number(process.env.ROUNDS ?? 5);

const median = (xs: number[]) => {
  const v = [...xs].sort((a, b) => a - b);
  const m = v.length >> 1;
  return v.length % 2 ? v[m] : (v[m - 1] + v[m]) / 2;
};

function waitFor(check: () => boolean, ms: number, what: string): Promise<void> {
  return new Promise((resolve, reject) => {
    const deadline = Date.now() + ms;
    const timer = setInterval(() => {
      if (check()) {
        clearInterval(timer);
        resolve();
      } else if (Date.now() > deadline) {
        clearInterval(timer);
        reject(new Error(`timed out waiting for ${what}`));
      }
    }, 1);
  });
}

const hub = await startHub({ port: 0, host: '127.0.0.1', handover: true });
const url = `${hub.url}/hub`;
const worker = spawn(process.execPath, workerProcessArgs({ hubUrl: hub.url, id: 'bench-worker', capacity: 100_000 }), { cwd: ROOT, stdio: ['ignore', 'ignore', 'pipe'] });
await new Promise<void>((resolve) => worker.stderr!.on('data', (c: Buffer) => c.toString().includes('ready') && resolve()));

const watcher = await CamClient.connect({ url, ownerId: 'bench-watcher', ownerKind: 'external', logLevel: 'none' });
let onChange: (id: string) => void = () => {};
let onState: (s: AgentState) => void = () => {};
watcher.on('OwnershipChanged', (o) => onChange(o.id));
watcher.on('AgentStateBatch', (b) => b.states.forEach((s) => onState(s)));
await watcher.subscribe({ topics: ['OwnershipChanged', 'AgentState'], batched: true });

const results: Record<string, { baselineMs: number; ownedMs: number; firstStateMs: number; ratio: number }> = {};
let round = 0;
for (const n of SIZES) {
  const baseline: number[] = [];
  const owned: number[] = [];
  const first: number[] = [];
  for (let r = 0; r < ROUNDS; r++) {
    const ownerId = `bench-tab-${++round}`;
    const tab = await CamClient.connect({ url, ownerId, ownerKind: 'tab', logLevel: 'none', reconnect: false });
    const ids = Array.from({ length: n }, (_, i) => `${ownerId}.a${i}`);
    const epochs = new Map<string, number>();
    for (const [i, id] of ids.entries()) {
      const state: AgentState = { id, seq: 0, t: 0, position: [i % 100 * 10, Math.floor(i / 100) * 10, 60], velocity: [5, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
      const { epoch } = await tab.announce({ id, type: 'quadrotor', ownerId, ownerKind: 'tab', name: id, state });
      epochs.set(id, epoch);
    }
    // Baseline: one batch of N states from the tab to the subscriber.
    let seen = new Set<string>();
    onState = (s) => s.id.startsWith(`${ownerId}.`) && s.seq === 1 && seen.add(s.id);
    let t0 = performance.now();
    tab.publishStates(ids.map((id, i) => ({ id, seq: 1, t: 0.1, position: [i % 100 * 10 + 0.5, Math.floor(i / 100) * 10, 60], velocity: [5, 0, 0], attitude: [0, 0, 0], mode: 'hold', epoch: epochs.get(id)! })));
    await waitFor(() => seen.size === n, 10_000, 'the baseline batch');
    baseline.push(performance.now() - t0);

    // Hand-over: close cleanly; count ownership changes and the worker's first states.
    const changed = new Set<string>();
    seen = new Set<string>();
    let ownedAt = 0;
    onChange = (id) => {
      if (!id.startsWith(`${ownerId}.`)) return;
      changed.add(id);
      if (changed.size === n) ownedAt = performance.now();
    };
    onState = (s) => s.id.startsWith(`${ownerId}.`) && s.epoch !== undefined && s.epoch > epochs.get(s.id)! && seen.add(s.id);
    t0 = performance.now();
    await tab.close();
    await waitFor(() => seen.size === n && ownedAt > 0, 20_000, 'the worker states');
    owned.push(ownedAt - t0);
    first.push(performance.now() - t0);
    for (const id of ids) await hub.cam.ownership.remove(id, 'operator');
  }
  const b = median(baseline);
  const f = median(first);
  results[`n${n}`] = { baselineMs: b, ownedMs: median(owned), firstStateMs: f, ratio: f / b };
  console.log(`N=${n}: one state batch through the hub ${b.toFixed(1)} ms (baseline); hand-over: all owned by the worker ${median(owned).toFixed(1)} ms, a worker state of every agent ${f.toFixed(1)} ms (${(f / b).toFixed(1)}x the baseline); medians of ${ROUNDS}`);
}

mkdirSync(new URL('./results/', import.meta.url), { recursive: true });
writeFileSync(new URL('./results/handover.json', import.meta.url), `${JSON.stringify({ rounds: ROUNDS, results }, null, 2)}\n`);
await watcher.close();
worker.kill('SIGTERM');
await hub.close();
process.exit(0);
