// The convoy step (ConvoySwarm, ThreadedConvoySwarm) as it was before the step was cut into a gather
// phase with the validity boxes, lanes finished as they come, builds on the threads and skipped
// partners: kept only as the same-run baseline of bench/convoy-step.ts. Do not import it elsewhere.

import { createRequire } from 'node:module';
import { pathToFileURL } from 'node:url';
import { MessageChannel, type MessagePort, Worker, receiveMessageOnPort } from 'node:worker_threads';
import { ConvoySwarm, type ConvoySwarmOptions, MAX_LANES } from './convoySwarm';
import { type LaneBuffers, PARAM, PHASE_FINISH, PHASE_ID_MASK, PHASE_SWEEP, WORK, claimLane } from './convoyThreadsShared';

// ConvoySwarm with its lanes (listLanes.ts) spread over worker threads (Node only: import it from
// '@cam/sim/threads'; the package's main entry stays free of Node modules for the browser). The
// agents, the slot records and the list live in SharedArrayBuffers. A step has two phases: gather
// and sweep, then (after the caller has added the spill records into their slots) finish and
// integrate. In each phase the caller and the workers claim lanes one at a time from a shared
// counter until none is left, so a worker the machine does not schedule leaves its lanes to the
// others instead of holding the step up. The numbers depend on the lane count only, never on who
// ran which lane: a ThreadedConvoySwarm gives bit for bit what a ConvoySwarm with the same `lanes`
// gives in one thread (test/convoyThreads.test.ts).
//
// The caller waits in Atomics.wait (a step is synchronous, as ConvoySwarm's). The workers are
// unref'd: a process that never calls close() still exits. A worker that fails makes the step throw
// with its error; lanes not finished within WAIT_LIMIT_MS make it throw too.

export interface ThreadedConvoySwarmOptions extends ConvoySwarmOptions {
  /** Worker threads besides the caller's (1 to MAX_WORKERS). */
  workers: number;
}

export const MAX_WORKERS = 15;
/** Lanes per thread by default: small enough pieces that a descheduled thread holds little up. */
export const LANES_PER_THREAD = 4;
/** How long a step waits for its lanes before it fails (the first step includes the workers' start). */
const WAIT_LIMIT_MS = 60_000;
const WAIT_SLICE_MS = 100;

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
  private readonly workers: Worker[] = [];
  private readonly ports: MessagePort[] = [];
  private readonly work = new Int32Array(new SharedArrayBuffer(4 * WORK.size));
  private readonly params = new Float64Array(new SharedArrayBuffer(8 * PARAM.size));
  private phaseId = 0;
  private closed = false;

  constructor(options: ThreadedConvoySwarmOptions) {
    const workers = options.workers;
    if (!Number.isInteger(workers) || workers < 1 || workers > MAX_WORKERS) throw new Error(`ThreadedConvoySwarm: workers must be an integer from 1 to ${MAX_WORKERS}, got ${workers}`);
    const lanes = options.lanes ?? Math.min(MAX_LANES, LANES_PER_THREAD * (workers + 1));
    if (!(lanes >= workers + 1)) throw new Error(`ThreadedConvoySwarm: lanes must be at least workers + 1 (${workers + 1}), got ${lanes}`);
    super({ ...options, lanes });
    const url = workerEntry();
    for (let t = 0; t < workers; t++) {
      const channel = new MessageChannel();
      const worker = new Worker(url, {
        workerData: { work: this.work, params: this.params, port: channel.port2, k: this.k, fk: { ...this.fk }, lanes },
        transferList: [channel.port2],
      });
      worker.unref();
      channel.port1.unref();
      // A worker that fails while the caller waits reports through the work words; this keeps an
      // 'error' event between steps from being unhandled.
      worker.on('error', () => {});
      this.workers.push(worker);
      this.ports.push(channel.port1);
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
    for (const port of this.ports) port.postMessage(buffers);
  }

  protected override sweepLanes(): void {
    const id = this.begin(PHASE_SWEEP);
    for (let l = claimLane(this.work, id, this.lanes); l >= 0; l = claimLane(this.work, id, this.lanes)) {
      this.sweepLane(l);
      Atomics.add(this.work, WORK.done, 1);
    }
    this.join();
  }

  protected override finishLanes(dt: number): void {
    this.params[PARAM.dt] = dt;
    this.params[PARAM.maxAccel] = this.fk.maxAccel;
    this.params[PARAM.maxSpeed] = this.fk.maxSpeed;
    const id = this.begin(PHASE_FINISH);
    for (let l = claimLane(this.work, id, this.lanes); l >= 0; l = claimLane(this.work, id, this.lanes)) {
      this.finishLane(l, dt);
      Atomics.add(this.work, WORK.done, 1);
    }
    this.join();
  }

  /** Lanes the worker threads ran so far (the caller ran the rest). */
  get lanesByWorkers(): number {
    return Atomics.load(this.work, WORK.byWorkers);
  }

  /** Stops the worker threads; the swarm cannot step after this. */
  async close(): Promise<void> {
    if (this.closed) return;
    this.closed = true;
    Atomics.store(this.work, WORK.stop, 1);
    Atomics.add(this.work, WORK.seq, 1);
    Atomics.notify(this.work, WORK.seq);
    await Promise.all(this.workers.map((w) => w.terminate()));
  }

  /** Opens a phase: its id and kind, no lane claimed or done yet; wakes the workers. */
  private begin(kind: number): number {
    if (this.closed) throw new Error('ThreadedConvoySwarm: step after close()');
    const work = this.work;
    const id = (this.phaseId = (this.phaseId + 1) & PHASE_ID_MASK);
    Atomics.store(work, WORK.kind, kind);
    Atomics.store(work, WORK.phaseId, id);
    Atomics.store(work, WORK.done, 0);
    Atomics.store(work, WORK.next, id << 8);
    Atomics.add(work, WORK.seq, 1);
    Atomics.notify(work, WORK.seq);
    return id;
  }

  /** Waits until every lane of the phase is done (the caller ran what the workers did not claim). */
  private join(): void {
    const work = this.work;
    let waited = 0;
    for (;;) {
      const done = Atomics.load(work, WORK.done);
      if (done === this.lanes) break;
      if (Atomics.wait(work, WORK.done, done, WAIT_SLICE_MS) === 'timed-out' && (waited += WAIT_SLICE_MS) >= WAIT_LIMIT_MS) {
        throw new Error(`ThreadedConvoySwarm: worker threads did not finish their lanes within ${WAIT_LIMIT_MS} ms`);
      }
    }
    if (Atomics.load(work, WORK.failed) !== 0) {
      let report = 'no report';
      for (const port of this.ports) {
        const m = receiveMessageOnPort(port);
        if (m !== undefined) report = String(m.message);
      }
      throw new Error(`ThreadedConvoySwarm: a worker thread failed: ${report}`);
    }
  }
}
