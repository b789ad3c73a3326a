import { createRequire } from 'node:module';
import { pathToFileURL } from 'node:url';
import { MessageChannel, type MessagePort, Worker, receiveMessageOnPort } from 'node:worker_threads';
import { ConvoySwarm, type ConvoySwarmOptions, MAX_LANES } from './convoySwarm';
import { planLaneSpill } from './listLanes';
import { type ScanBuffers, scanChunk } from './neighbourList';
import { type LaneBuffers, PARAM, PHASE_GATHER, PHASE_ID_MASK, PHASE_PLAN, PHASE_SCAN, PHASE_STEP, type WorkerMessage, WAIT_LIMIT_MS, WAIT_SLICE_MS, WORK, awaitSwept, claimLane, markSwept, phaseTasks } from './convoyThreadsShared';

// ConvoySwarm with its lanes (listLanes.ts) spread over worker threads (Node only: import it from
// '@cam/sim/threads'; the package's main entry stays free of Node modules for the browser). The
// agents, the slot records and the list live in SharedArrayBuffers. A step has two phases: the
// lanes' gather (with the displacement boxes the list's validity test reads; after a rebuild, the
// gather again), then every lane's sweep followed by every lane's finish and integration. In each
// phase the caller and the workers claim tasks one at a time, in order, from a shared counter until
// none is left, so a worker the machine does not schedule leaves its lanes to the others instead
// of holding the step up. A lane's finish waits only for the sweeps of the lanes up to it (the
// only ones that credit its slots; it adds their spill records itself), so early lanes finish
// while late ones still sweep and the phase has no barrier in its middle. The numbers depend on the lane count only, never on who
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
  /** Per lane: the id of the last phase in which it swept. */
  private readonly swept = new Int32Array(new SharedArrayBuffer(4 * MAX_LANES));
  private tasksRun = 0;
  private scan: ScanBuffers | null = null;
  private planned = false;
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
        workerData: { work: this.work, swept: this.swept, params: this.params, port: channel.port2, k: this.k, fk: { ...this.fk }, lanes },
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

  protected override replan(scan: ScanBuffers): void {
    super.replan(scan);
    this.planned = true;
  }

  /** After a build: the lanes' buffers (new arrays, some of them) to the workers, then the lanes planned on every thread. */
  protected override planLanes(): void {
    const buffers: LaneBuffers = {
      n: this.n,
      pos: this.pos,
      vel: this.vel,
      buildPos: this.buildPos,
      boxes: this.boxes,
      acc: this.acc,
      lref: this.lref,
      records: this.records,
      offsets: this.offsets,
      order: this.order,
      slotStart: this.slotStart,
      laneStart: this.plan.laneStart,
      spillStart: this.plan.spillStart,
      spillEnd: this.plan.spillEnd,
      spillTarget: this.plan.spillTarget,
    };
    const message: WorkerMessage = { lanes: buffers };
    for (const port of this.ports) port.postMessage(message);
    Atomics.add(this.work, WORK.posted, 1);
    this.phase(PHASE_PLAN, 0);
  }

  protected override buildChunks(): number {
    return this.lanes;
  }

  protected override scanList(scan: ScanBuffers): void {
    this.scan = scan;
    const message: WorkerMessage = { scan };
    for (const port of this.ports) port.postMessage(message);
    Atomics.add(this.work, WORK.posted, 1);
    this.phase(PHASE_SCAN, 0);
  }

  protected override gatherLanes(): void {
    // before the first build every lane is empty, and the workers have no buffers yet
    if (!this.planned) super.gatherLanes();
    else this.phase(PHASE_GATHER, 0);
  }

  protected override sweepAndFinishLanes(dt: number): void {
    this.params[PARAM.dt] = dt;
    this.params[PARAM.maxAccel] = this.fk.maxAccel;
    this.params[PARAM.maxSpeed] = this.fk.maxSpeed;
    this.phase(PHASE_STEP, dt);
  }

  /** Runs a phase: the caller claims tasks as the workers do, then waits for the rest. */
  private phase(kind: number, dt: number): void {
    const tasks = phaseTasks(kind, this.lanes);
    const id = this.begin(kind);
    const { work, lanes } = this;
    for (let t = claimLane(work, id, tasks); t >= 0; t = claimLane(work, id, tasks)) {
      if (kind === PHASE_GATHER) this.gatherLane(t);
      else if (kind === PHASE_SCAN) scanChunk(this.scan!, t);
      else if (kind === PHASE_PLAN) planLaneSpill(this.scan!.partner, this.slotStart, this.n, this.plan, t, this.offsets, this.mark, this.spillOf);
      else if (t < lanes) {
        this.sweepLane(t);
        markSwept(this.swept, t, id);
      } else if (awaitSwept(this.swept, work, t - lanes, id)) this.finishLane(t - lanes, dt);
      Atomics.add(work, WORK.done, 1);
    }
    this.join(tasks);
    this.tasksRun += tasks;
  }

  /** Lane tasks (a lane's gather, sweep or finish) the worker threads ran so far (the caller ran the rest). */
  get lanesByWorkers(): number {
    return Atomics.load(this.work, WORK.byWorkers);
  }

  /** The share of all lane tasks so far that the worker threads ran. */
  get workerShare(): number {
    return this.tasksRun === 0 ? 0 : this.lanesByWorkers / this.tasksRun;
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

  /** Waits until every task of the phase is done (the caller ran what the workers did not claim). */
  private join(tasks: number): void {
    const work = this.work;
    let waited = 0;
    for (;;) {
      const done = Atomics.load(work, WORK.done);
      if (done === tasks) break;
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
