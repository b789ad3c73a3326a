// Cost per state of taking in a PublishStates invocation over MessagePack: decoding the message,
// the depth limit, the Invocation's fields and the batch check (parseStateBatch), for batches of
// 1,000 states encoded as the official JS client encodes them (@microsoft/signalr-protocol-msgpack).
// Two paths in the same run, interleaved round by round:
//   previous  @msgpack/msgpack's Decoder, the depth walk, the per-state check as it was
//   new       the hub's decoder (depth counted while decoding, short strings cached), the batch check
// and each phase on its own (decode alone, check alone). The batches cycle over 10,000 agent ids, as
// world-10k's publishers do, so the string cache sees as many ids as the hub does there.
//
// Run: npm run bench -- msgpack-decode
// Env: BENCH_REPS (rounds, default 41), BENCH_MESSAGES (messages per round and path, default 20).
// Prints the median CPU ns per state of each path and phase, and the ratio previous/new;
// writes bench/results/msgpack-decode.json.
import { mkdirSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { MessageType as ClientMessageType } from '@microsoft/signalr';
import { MessagePackHubProtocol } from '@microsoft/signalr-protocol-msgpack';
import type { AgentState } from '@cam/protocol';
import { parseStateBatch } from '../apps/hub/src/cam/inbound';
import { MessageType, type HubMessage } from '../apps/hub/src/signalr/messages';
import { decodeMessagePackReference, decodeMessagePackValue, messageOf } from '../apps/hub/src/signalr/protocols/messagepack';
import { isPlainAgentStateList as previousList } from './lib/fast-state-previous';
import { median } from './lib/stats';

const REPS = Number(process.env.BENCH_REPS ?? 41);
const MESSAGES = Number(process.env.BENCH_MESSAGES ?? 20);
for (const [name, v] of [['BENCH_REPS', REPS], ['BENCH_MESSAGES', MESSAGES]] as const) {
  if (!Number.isInteger(v) || v <= 0) {
    console.error(`${name} must be a positive integer, got '${v}'.`);
    process.exit(2);
  }
}

const BATCH = 1_000;
const AGENTS = 10_000;

/** A state as world-10k's publishers send it (hovering on a circle), seeded by its index. */
function stateOf(i: number, seq: number): AgentState {
  const a = (i * 0.37 + seq * 0.1) % (2 * Math.PI);
  const p = i < AGENTS / 2 ? 0 : 1;
  return {
    id: `w${p}-${i % (AGENTS / 2)}`,
    seq,
    t: seq * 0.1 + i * 1e-4,
    position: [((i % 100) - 50) * 40 + Math.cos(a) * 30, (Math.floor(i / 100) - 50) * 40 + Math.sin(a) * 30, 60 + (i % 7) * 5],
    velocity: [-Math.sin(a) * 1.5, Math.cos(a) * 1.5, 0],
    attitude: [0, 0, a],
    mode: 'hold',
  };
}

/** The MessagePack bytes of a non-blocking PublishStates invocation, without the VarInt length prefix. */
function clientMessage(states: AgentState[]): Buffer {
  const framed = Buffer.from(
    new MessagePackHubProtocol().writeMessage({ type: ClientMessageType.Invocation, target: 'PublishStates', arguments: [{ states }], streamIds: [], headers: {} }),
  );
  let at = 0;
  while (framed[at] & 0x80) at++;
  return framed.subarray(at + 1);
}

const messages = Array.from({ length: AGENTS / BATCH }, (_, b) => clientMessage(Array.from({ length: BATCH }, (_, j) => stateOf(b * BATCH + j, 7))));

function statesOf(m: HubMessage | undefined): unknown {
  if (m?.type !== MessageType.Invocation || m.target !== 'PublishStates') throw new Error('not a PublishStates invocation');
  return m.arguments[0];
}

/** The batch check as it was: one key, then the previous per-state check of every state. */
function previousBatch(value: unknown): boolean {
  const batch = value as Record<string, unknown>;
  let keys = 0;
  for (const _ in batch) keys++;
  return keys === 1 && previousList(batch.states);
}

let sink = 0;
const decoded = {
  previous: messages.map((m) => statesOf(messageOf(decodeMessagePackReference(m)))),
  new: messages.map((m) => statesOf(messageOf(decodeMessagePackValue(m)))),
};

const variants: { name: string; run: (i: number) => void }[] = [
  {
    name: 'previous: decode + check',
    run: (i) => {
      if (!previousBatch(statesOf(messageOf(decodeMessagePackReference(messages[i]))))) throw new Error('refused');
    },
  },
  {
    name: 'new: decode + check',
    run: (i) => {
      sink += parseStateBatch(statesOf(messageOf(decodeMessagePackValue(messages[i])))).states.length;
    },
  },
  { name: 'previous: decode', run: (i) => void (sink += decodeMessagePackReference(messages[i]) === null ? 1 : 0) },
  { name: 'new: decode', run: (i) => void (sink += decodeMessagePackValue(messages[i]) === null ? 1 : 0) },
  {
    name: 'previous: check',
    run: (i) => {
      if (!previousBatch(decoded.previous[i])) throw new Error('refused');
    },
  },
  { name: 'new: check', run: (i) => void (sink += parseStateBatch(decoded.new[i]).states.length) },
];

/** CPU ns per state of one round (CPU time of this process: the machine may be shared). */
function round(run: (i: number) => void): number {
  const t0 = process.cpuUsage();
  for (let k = 0; k < MESSAGES; k++) run(k % messages.length);
  const used = process.cpuUsage(t0);
  return ((used.user + used.system) * 1e3) / (MESSAGES * BATCH);
}

for (const v of variants) round(v.run); // warm-up, not counted
const samples = new Map<string, number[]>(variants.map((v) => [v.name, []]));
for (let r = 0; r < REPS; r++) for (const v of variants) samples.get(v.name)!.push(round(v.run));

const ns = (name: string) => median(samples.get(name)!);
console.log(
  `msgpack-decode: PublishStates of ${BATCH} states (${messages[0].length} bytes, official JS client encoding) over ${AGENTS} ids; ` +
    `${MESSAGES} messages per round, ${REPS} rounds, median CPU ns per state`,
);
const rows = ['decode + check', 'decode', 'check'].map((phase) => {
  const previous = ns(`previous: ${phase}`);
  const now = ns(`new: ${phase}`);
  return { phase, previousNs: Number(previous.toFixed(1)), newNs: Number(now.toFixed(1)), ratio: Number((previous / now).toFixed(2)) };
});
console.table(rows);
if (sink < 0) console.log(sink);

const out = fileURLToPath(new URL('results/', import.meta.url));
mkdirSync(out, { recursive: true });
writeFileSync(`${out}msgpack-decode.json`, JSON.stringify({ batch: BATCH, messages: MESSAGES, reps: REPS, rows, samples: Object.fromEntries(samples) }, null, 2) + '\n');
