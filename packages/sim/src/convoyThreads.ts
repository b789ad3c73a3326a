import { createRequire } from 'node:module';
import { pathToFileURL } from 'node:url';
import { MessageChannel, type MessagePort, Worker, receiveMessageOnPort } from 'node:worker_threads';
import { ConvoySwarm, type ConvoySwarmOptions } from './convoySwarm';
import { CONTROL, type LaneBuffers, PARAM, PHASE_FINISH, PHASE_SWEEP } from './convoyThreadsShared';

// ConvoySwarm with its lanes (listLanes.ts) spread over worker threads (Node only: import it from
// '@cam/sim/threads'; the package's main entry stays free of Node modules for the browser). The
// agents, the slot records and the list live in SharedArrayBuffers. A step has two phases, each
// run by every thread on its own lanes: gather and sweep, then (after the main thread has added the
// spill records into their slots) finish and integrate. Lane l runs on thread l mod (workers + 1),
// thread 0 being the caller's. The numbers depend on the lane count only, so a ThreadedConvoySwarm
// gives bit for bit what a ConvoySwarm with the same `lanes` gives in one thread
// (test/convoyThreads.test.ts).
//
// The caller waits in Atomics.wait for the workers (a step is synchronous, as ConvoySwarm's). The
// workers are unref'd: a process that never calls close() still exits. A worker that fails makes
// the step throw with its error; one that does not answer within WAIT_LIMIT_MS makes it throw too.

export interface ThreadedConvoySwarmOptions extends ConvoySwarmOptions {
  /** Worker threads besides the caller's (1 to MAX_WORKERS). */
  workers: number;
}

export const MAX_WORKERS = 15;
/** How long a step waits for a worker before it fails (the first step includes the worker's start). */
const WAIT_LIMIT_MS = 60_000;
const WAIT_SLICE_MS = 100;

interface Lane {
  worker: Worker;
  control: Int32Array;
  port: MessagePort;
}

/**
 * The worker's module. Run from TypeScript sources (through tsx), a worker does not inherit the
 * loader, so it starts from a small module that registers tsx and then imports the worker.
 */
function workerEntry(): URL {
  const worker = new URL('./convoyLaneWorker.ts', import.meta.url);
  if (!import.meta.url.endsWith('.ts')) return new URL('./convoyLaneWorker.js', import.meta.url);
  const tsx = pathToFileURL(createRequire(import.meta.url).resolve('tsx/esm/api')).href.replace(/\.cjs$/, '.mjs');
  const source = `import { register } from ${JSON.stringify(tsx)};\nregister();\nawait import(${JSON.stringify(worker.href)});\n`;
  return new URL(`data:text/javascript,${encodeURIComponent(source)}`);
}

export class ThreadedConvoySwarm extends ConvoySwarm {
  private readonly threads: Lane[] = [];
  private readonly params = new Float64Array(new SharedArrayBuffer(8 * PARAM.size));
  private readonly threadCount: number;
  private closed = false;

  constructor(options: ThreadedConvoySwarmOptions) {
    const workers = options.workers;
    if (!Number.isInteger(workers) || workers < 1 || workers > MAX_WORKERS) throw new Error(`ThreadedConvoySwarm: workers must be an integer from 1 to ${MAX_WORKERS}, got ${workers}`);
    const lanes = options.lanes ?? workers + 1;
    if (!(lanes >= workers + 1)) throw new Error(`ThreadedConvoySwarm: lanes must be at least workers + 1 (${workers + 1}), got ${lanes}`);
    super({ ...options, lanes });
    this.threadCount = workers + 1;
    const url = workerEntry();
    for (let t = 1; t <= workers; t++) {
      const control = new Int32Array(new SharedArrayBuffer(4 * CONTROL.size));
      const channel = new MessageChannel();
      const mine: number[] = [];
      for (let l = t; l < lanes; l += this.threadCount) mine.push(l);
      const worker = new Worker(url, {
        workerData: { control, params: this.params, port: channel.port2, k: this.k, fk: { ...this.fk }, lanes: mine },
        transferList: [channel.port2],
      });
      worker.unref();
      channel.port1.unref();
      // A worker that fails while the caller waits reports through its control word; this keeps
      // an 'error' event between steps from being unhandled.
      worker.on('error', () => {});
      this.threads.push({ worker, control, port: channel.port1 });
    }
  }

  protected override float64(length: number): Float64Array {
    return new Float64Array(new SharedArrayBuffer(8 * length));
  }

  protected override int32(length: number): Int32Array {
    return new Int32Array(new SharedArrayBuffer(4 * length));
  }

  protected override replan(): void {
    super.replan();
    const buffers: LaneBuffers = {
      n: this.n,
      pos: this.pos,
      vel: this.vel,
      acc: this.acc,
      lref: this.lref,
      records: this.records,
      offsets: this.offsets,
      order: this.order,
      slotStart: this.slotStart,
      laneStart: this.plan.laneStart,
      spillStart: this.plan.spillStart,
      spillTarget: this.plan.spillTarget,
    };
    for (const t of this.threads) t.port.postMessage(buffers);
  }

  protected override sweepLanes(): void {
    this.start(PHASE_SWEEP);
    for (let l = 0; l < this.lanes; l += this.threadCount) this.sweepLane(l);
    this.join();
  }

  protected override finishLanes(dt: number): void {
    this.params[PARAM.dt] = dt;
    this.params[PARAM.maxAccel] = this.fk.maxAccel;
    this.params[PARAM.maxSpeed] = this.fk.maxSpeed;
    this.start(PHASE_FINISH);
    for (let l = 0; l < this.lanes; l += this.threadCount) this.finishLane(l, dt);
    this.join();
  }

  /** Stops the worker threads; the swarm cannot step after this. */
  async close(): Promise<void> {
    if (this.closed) return;
    this.closed = true;
    for (const t of this.threads) {
      Atomics.store(t.control, CONTROL.stop, 1);
      Atomics.add(t.control, CONTROL.seq, 1);
      Atomics.notify(t.control, CONTROL.seq);
    }
    await Promise.all(this.threads.map((t) => t.worker.terminate()));
  }

  private start(phase: number): void {
    if (this.closed) throw new Error('ThreadedConvoySwarm: step after close()');
    for (const t of this.threads) {
      Atomics.store(t.control, CONTROL.phase, phase);
      Atomics.add(t.control, CONTROL.seq, 1);
      Atomics.notify(t.control, CONTROL.seq);
    }
  }

  /** Waits until every worker has reported the current sequence. */
  private join(): void {
    for (const t of this.threads) {
      const seq = Atomics.load(t.control, CONTROL.seq);
      let waited = 0;
      for (;;) {
        const done = Atomics.load(t.control, CONTROL.done);
        if (done === seq) break;
        if (Atomics.wait(t.control, CONTROL.done, done, WAIT_SLICE_MS) === 'timed-out' && (waited += WAIT_SLICE_MS) >= WAIT_LIMIT_MS) {
          throw new Error(`ThreadedConvoySwarm: a worker thread did not answer within ${WAIT_LIMIT_MS} ms`);
        }
      }
      if (Atomics.load(t.control, CONTROL.failed) !== 0) {
        const report = receiveMessageOnPort(t.port);
        throw new Error(`ThreadedConvoySwarm: a worker thread failed: ${report ? String(report.message) : 'no report'}`);
      }
    }
  }
}
