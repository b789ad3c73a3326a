// Cost of reporting coalesced messages (HubOptions.onQueueEvent) on the path a slow receiver takes
// for every state sent to it: ServerConnection.enqueue into a queue whose socket takes nothing, so each
// keyed message replaces the queued one. Three variants in the same run, interleaved:
//   queue     OutboundQueue.push alone (the floor: the coalescing itself)
//   no hook   ServerConnection.enqueue without onQueueEvent
//   metrics   ServerConnection.enqueue with the CAM hub's hook (CamMetrics.queueEvent)
// Keys cycle over BENCH_KEYS agents, as per-agent state keys do.
//
// Run: node --import tsx bench/queue-events.ts
// Env: BENCH_KEYS (default 200), BENCH_OPS (enqueues per round, default 2000000), BENCH_REPS (rounds, default 7).
// Prints the median ns per enqueue of each variant and its ratio to `queue`; writes bench/results/queue-events.json.
import { mkdirSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { performance } from 'node:perf_hooks';
import { CamMetrics } from '../apps/hub/src/metrics';
import { ServerConnection, type ConnectionHost } from '../apps/hub/src/signalr/connection';
import { resolveOptions } from '../apps/hub/src/signalr/options';
import { Outbound, OutboundQueue } from '../apps/hub/src/signalr/outbound';
import { jsonProtocol } from '../apps/hub/src/signalr/protocols/json';
import type { Transport } from '../apps/hub/src/signalr/transports/transport';
import type { HubOptions } from '../apps/hub/src/signalr/types';
import { median } from './lib/stats';

const KEYS = Number(process.env.BENCH_KEYS ?? 200);
const OPS = Number(process.env.BENCH_OPS ?? 2_000_000);
const REPS = Number(process.env.BENCH_REPS ?? 7);
for (const [name, v] of [['BENCH_KEYS', KEYS], ['BENCH_OPS', OPS], ['BENCH_REPS', REPS]] as const) {
  if (!Number.isInteger(v) || v <= 0) {
    console.error(`${name} must be a positive integer, got '${v}'.`);
    process.exit(2);
  }
}

// One Outbound per key, built once: a broadcast shares its Outbound between receivers, so the
// per-receiver cost is the enqueue alone.
const outs = Array.from({ length: KEYS }, (_, i) => new Outbound({ type: 1, target: 'AgentState', arguments: [i] }, `AgentState:a-${i}`));

/** A WebSocket that is full: it takes nothing, so every message stays queued. */
const stuck: Transport = {
  name: 'WebSockets',
  formats: ['Text', 'Binary'],
  inherentKeepAlive: false,
  batches: false,
  framer: undefined,
  canWrite: () => false,
  write: () => undefined,
  flush: () => undefined,
  close: () => undefined,
  terminate: () => undefined,
};

function connection(options: HubOptions): ServerConnection {
  const host: ConnectionHost = {
    options: resolveOptions(options),
    protocols: new Map([[jsonProtocol.name, jsonProtocol]]),
    connected: () => {
      throw new Error('not used');
    },
    disconnected: () => undefined,
    forget: () => undefined,
    log: () => undefined,
  };
  const conn = new ServerConnection('bench', 'bench', host, undefined, false);
  conn.transport = stuck;
  conn.protocol = jsonProtocol;
  conn.state = 'connected';
  return conn;
}

type Variant = { name: string; run: () => number };

function timed(body: () => void): number {
  const t0 = performance.now();
  body();
  return ((performance.now() - t0) * 1e6) / OPS;
}

const metrics = new CamMetrics({ defaultMetrics: false });
const variants: Variant[] = [
  {
    name: 'queue',
    run: () => {
      const q = new OutboundQueue(4096, 4096 * 8);
      return timed(() => {
        for (let i = 0; i < OPS; i++) q.push(outs[i % KEYS]);
      });
    },
  },
  {
    name: 'no hook',
    run: () => {
      const c = connection({});
      return timed(() => {
        for (let i = 0; i < OPS; i++) c.enqueue(outs[i % KEYS]);
      });
    },
  },
  {
    name: 'metrics',
    run: () => {
      const c = connection({ onQueueEvent: metrics.queueEvent });
      return timed(() => {
        for (let i = 0; i < OPS; i++) c.enqueue(outs[i % KEYS]);
      });
    },
  },
];

// Warm-up round, not counted.
for (const v of variants) v.run();
const samples = new Map<string, number[]>(variants.map((v) => [v.name, []]));
for (let r = 0; r < REPS; r++) for (const v of variants) samples.get(v.name)!.push(v.run());

const base = median(samples.get('queue')!);
console.log(`queue-events: ${OPS} enqueues over ${KEYS} keys per round, ${REPS} rounds, median ns per enqueue`);
const rows = variants.map((v) => {
  const ns = median(samples.get(v.name)!);
  return { variant: v.name, nsPerEnqueue: Number(ns.toFixed(2)), ratioToQueue: Number((ns / base).toFixed(2)) };
});
console.table(rows);
const counted = Number((await metrics.registry.getSingleMetricAsString('cam_queue_drops_total')).match(/kind="coalesced"} (\d+)/)?.[1]);
console.log(`cam_queue_drops_total{kind="coalesced"} after the metrics rounds: ${counted}`);

const out = fileURLToPath(new URL('results/', import.meta.url));
mkdirSync(out, { recursive: true });
writeFileSync(`${out}queue-events.json`, JSON.stringify({ keys: KEYS, ops: OPS, reps: REPS, rows, samples: Object.fromEntries(samples) }, null, 2) + '\n');
