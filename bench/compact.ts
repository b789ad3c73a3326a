// Compact state frames against JSON: CPU per state to decode at a subscriber (Node), and the hub's
// CPU per delivery to build what it sends, in the same run.
//
//   node --import tsx bench/compact.ts          (or: npm run bench -- compact)
//   BENCH_STATES=1000 BENCH_ROUNDS=7 to change the shape
//
// Subscriber side: the bytes of one AgentStateBatch of N states as the hub sends them (JSON text,
// and MessagePack) against one AgentStateFrame of the same states (MessagePack bin, and base64 in
// JSON). Each decoder parses the whole SignalR message and reads every position, as a renderer
// would. Hub side: building the message once per batch (the SignalR layer's serialize-once), per
// state, with its share per delivery for 20 receivers. Medians of BENCH_ROUNDS rounds.
import { existsSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { fileURLToPath } from 'node:url';
import { Decoder } from '@msgpack/msgpack';
import { StateFrameDecoder, assembleFrame, encodeBlock, type AgentState } from '@cam/protocol';
import { rng } from '@cam/testing';
import { jsonProtocol } from '../apps/hub/src/signalr/protocols/json';
import { messagePackProtocol } from '../apps/hub/src/signalr/protocols/messagepack';
import { MessageType, type HubMessage } from '../apps/hub/src/signalr/messages';
import { median } from './lib/stats';

const N = Number(process.env.BENCH_STATES ?? 1_000);
const ROUNDS = Number(process.env.BENCH_ROUNDS ?? 7);
const RECEIVERS = 20;
const MODES = ['hold', 'waypoint', 'convoy'] as const;

const r = rng(14);
const states: AgentState[] = Array.from({ length: N }, (_, i) => ({
  id: `worker-1:vtol-${i}`,
  seq: 1000 + i,
  t: 100 + r(),
  position: [(r() * 2 - 1) * 20_000, (r() * 2 - 1) * 20_000, r() * 600],
  velocity: [(r() * 2 - 1) * 60, (r() * 2 - 1) * 60, r() * 4],
  attitude: [r() * 0.1, r() * 0.1, r() * 6.28],
  mode: MODES[i % 3],
  epoch: 1,
}));
const handles = new Map(states.map((s, i) => [s.id, i + 1]));
const handleOf = (id: string) => handles.get(id)!;
const invocation = (target: string, arg: unknown): HubMessage => ({ type: MessageType.Invocation, target, arguments: [arg] });

/** CPU ns per state of `fn` (which handles one batch of N), over enough repetitions to take ~150 ms of CPU. */
function nsPerState(fn: () => void): number {
  fn();
  let reps = 1;
  for (;;) {
    // CPU time of this process (user + system), not wall time: the machine is shared.
    const c0 = process.cpuUsage();
    for (let i = 0; i < reps; i++) fn();
    const c = process.cpuUsage(c0);
    const ns = (c.user + c.system) * 1000;
    if (ns > 150e6) return ns / reps / N;
    reps *= 2;
  }
}

function measure(fn: () => void): number {
  const runs: number[] = [];
  for (let i = 0; i < ROUNDS; i++) runs.push(nsPerState(fn));
  return median(runs);
}

// ---- what the hub sends
const jsonBytes = jsonProtocol.write(invocation('AgentStateBatch', { states }));
const packBatchBytes = messagePackProtocol.write(invocation('AgentStateBatch', { states }));
const frame = assembleFrame([encodeBlock(states, handleOf)], 1, Date.now());
const packFrameBytes = messagePackProtocol.write(invocation('AgentStateFrame', { frame }));
const jsonFrameBytes = jsonProtocol.write(invocation('AgentStateFrame', { frame }));

// ---- subscriber decoders: parse the message, read every position into the renderer's buffer
const positions = new Float32Array(3 * N);
const sink = { sum: 0 };
const pack = new Decoder();
const frames = new StateFrameDecoder();
const unframe = (b: Buffer) => b.subarray(varintLength(b));

function readStates(list: AgentState[]): void {
  for (let i = 0; i < list.length; i++) {
    const p = list[i].position;
    positions[3 * i] = p[0];
    positions[3 * i + 1] = p[1];
    positions[3 * i + 2] = p[2];
  }
  sink.sum += positions[0];
}

function readFrame(): void {
  const n = frames.count;
  positions.set(frames.position.subarray(0, 3 * n));
  sink.sum += positions[0] + frames.handle[n - 1];
}

const subscriber = {
  'JSON AgentStateBatch': () => {
    const m = JSON.parse(jsonBytes.toString('utf8', 0, jsonBytes.length - 1)) as { arguments: [{ states: AgentState[] }] };
    readStates(m.arguments[0].states);
  },
  'MessagePack AgentStateBatch': () => {
    const m = pack.decode(unframe(packBatchBytes)) as unknown[];
    readStates((m[4] as [{ states: AgentState[] }])[0].states);
  },
  'MessagePack AgentStateFrame': () => {
    const m = pack.decode(unframe(packFrameBytes)) as unknown[];
    frames.decode((m[4] as [{ frame: Uint8Array }])[0].frame);
    readFrame();
  },
  'JSON AgentStateFrame (base64)': () => {
    const m = JSON.parse(jsonFrameBytes.toString('utf8', 0, jsonFrameBytes.length - 1)) as { arguments: [{ frame: string }] };
    frames.decode(m.arguments[0].frame);
    readFrame();
  },
};

// ---- hub side: build the message once per batch
const hub = {
  'JSON AgentStateBatch': () => void jsonProtocol.write(invocation('AgentStateBatch', { states })),
  'MessagePack AgentStateFrame': () => void messagePackProtocol.write(invocation('AgentStateFrame', { frame: assembleFrame([encodeBlock(states, handleOf)], 1, 0) })),
  'MessagePack AgentStateBatch': () => void messagePackProtocol.write(invocation('AgentStateBatch', { states })),
};

function varintLength(b: Buffer): number {
  let i = 0;
  while (b[i] & 0x80) i++;
  return i + 1;
}

console.log(`load average ${loadavg().map((l) => l.toFixed(1)).join(' ')} on ${cpus().length} cores`);
console.log(`compact frames: ${N} states per batch, medians of ${ROUNDS} rounds (Node ${process.version})`);
console.log(`bytes per state: JSON batch ${(jsonBytes.length / N).toFixed(1)}, MessagePack batch ${(packBatchBytes.length / N).toFixed(1)}, MessagePack frame ${(packFrameBytes.length / N).toFixed(1)}, JSON frame (base64) ${(jsonFrameBytes.length / N).toFixed(1)}`);
console.log('\nsubscriber: CPU per state to decode (parse the message, read every position)');
const base = measure(subscriber['JSON AgentStateBatch']);
for (const [name, fn] of Object.entries(subscriber)) {
  const ns = name === 'JSON AgentStateBatch' ? base : measure(fn);
  console.log(`  ${name.padEnd(32)} ${ns.toFixed(1).padStart(8)} ns/state   ${(base / ns).toFixed(1).padStart(6)}x less than JSON`);
}
console.log(`\nhub: CPU per state to build the message (once per batch); per delivery with ${RECEIVERS} receivers`);
const hubBase = measure(hub['JSON AgentStateBatch']);
for (const [name, fn] of Object.entries(hub)) {
  const ns = name === 'JSON AgentStateBatch' ? hubBase : measure(fn);
  console.log(`  ${name.padEnd(32)} ${ns.toFixed(1).padStart(8)} ns/state   ${(ns / RECEIVERS).toFixed(2).padStart(7)} ns/delivery   ${(hubBase / ns).toFixed(1).padStart(6)}x less than JSON`);
}
if (sink.sum === 42) console.log('');

// ---- headless Chromium: the same decode on a browser's main thread (skipped without Chromium)
const CHROMIUM = process.env.CHROMIUM_PATH ?? '/usr/bin/chromium';
if (process.env.BENCH_BROWSER !== '0' && existsSync(CHROMIUM)) {
  const { build } = await import('esbuild');
  const bundle = await build({ entryPoints: [fileURLToPath(new URL('./lib/decode-page.ts', import.meta.url))], bundle: true, write: false, format: 'iife', globalName: 'decodeBench', platform: 'browser' });
  const { chromium } = await import('playwright-core');
  const { CHROMIUM_ARGS } = await import('../e2e/playwright.config');
  const browser = await chromium.launch({ executablePath: CHROMIUM, args: CHROMIUM_ARGS });
  try {
    const page = await browser.newPage();
    await page.addScriptTag({ content: bundle.outputFiles[0].text });
    const got = await page.evaluate(([n, rounds]) => (window as unknown as { decodeBench: { run(n: number, r: number): Record<string, number> } }).decodeBench.run(n, rounds), [N, ROUNDS] as const);
    console.log(`\nheadless Chromium (${browser.version()}): main-thread time per state to decode (wall clock, performance.now)`);
    const json = got['JSON AgentStateBatch'];
    for (const [name, ns] of Object.entries(got)) {
      if (name === 'sink') continue;
      console.log(`  ${name.padEnd(32)} ${ns.toFixed(1).padStart(8)} ns/state   ${(json / ns).toFixed(1).padStart(6)}x less than JSON`);
    }
  } finally {
    await browser.close();
  }
} else {
  console.log(`\nheadless Chromium: skipped (no ${CHROMIUM}, or BENCH_BROWSER=0)`);
}
