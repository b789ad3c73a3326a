import { type MessagePort, receiveMessageOnPort, workerData } from 'node:worker_threads';
import { type LanePlan, gatherSpill, planLaneSpill, reduceSpillInto } from './listLanes';
import { type FinishConstants, finishAndIntegrate, gatherChecked, sweepList } from './listSweep';
import { DISPLACEMENT_BOX, type ScanBuffers, scanChunk } from './neighbourList';
import type { PairConstants } from './pairSweep';
import { type LaneBuffers, PARAM, PHASE_GATHER, PHASE_PLAN, PHASE_SCAN, WORK, type WorkerMessage, awaitSwept, claimLane, markSwept, phaseTasks } from './convoyThreadsShared';

// One worker thread of ThreadedConvoySwarm (convoyThreads.ts). Woken through WORK.seq, it claims
// tasks of the current phase until none is left (claimLane), runs each, and counts it in WORK.done.
// It blocks in Atomics.wait between phases and never returns to its event loop; buffers arrive on
// its port and are read synchronously (receiveMessageOnPort) before a task when WORK.posted says
// something was posted since it last looked. The caller unrefs it,
// so a process whose swarm is never closed still exits. The lane functions are ConvoySwarm's
// gatherLane, sweepLane and finishLane on the shared buffers.

interface Init {
  work: Int32Array;
  swept: Int32Array;
  params: Float64Array;
  port: MessagePort;
  k: PairConstants;
  fk: FinishConstants;
  lanes: number;
}

const { work, swept, params, port, k, fk, lanes } = workerData as Init;
let buffers: LaneBuffers | null = null;
let scan: ScanBuffers | null = null;
/** WORK.posted when this thread last read its port. */
let read = 0;

function gather(b: LaneBuffers, l: number): void {
  gatherChecked(b.pos, b.vel, b.buildPos, b.order, b.laneStart[l], b.laneStart[l + 1], b.records, b.boxes, DISPLACEMENT_BOX * l);
  gatherSpill(b.pos, b.vel, b.order, b.spillTarget, b.spillStart[l], b.spillEnd[l], b.n, b.records);
}

function sweep(b: LaneBuffers, l: number): void {
  sweepList(b.records, k, b.offsets, b.slotStart, b.laneStart[l], b.laneStart[l + 1]);
}

function finish(b: LaneBuffers, l: number): void {
  fk.maxAccel = params[PARAM.maxAccel];
  fk.maxSpeed = params[PARAM.maxSpeed];
  const s0 = b.laneStart[l];
  const s1 = b.laneStart[l + 1];
  if (l > 0) reduceSpillInto(b.records, b, l, b.n, s0, s1);
  finishAndIntegrate(b.records, b.order, s0, s1, fk, b.lref, params[PARAM.dt], b.pos, b.vel, b.acc);
}

/** This thread's scratch for planLaneSpill (n entries each). */
let mark = new Int32Array(0);
let spillOf = new Int32Array(0);

function plan(b: LaneBuffers, l: number): void {
  if (scan === null) throw new Error('no scan buffers before a plan');
  if (mark.length < b.n) {
    mark = new Int32Array(b.n);
    spillOf = new Int32Array(b.n);
  }
  const lanePlan: LanePlan = b;
  planLaneSpill(scan.partner, b.slotStart, b.n, lanePlan, l, b.offsets, mark, spillOf);
}

function run(kind: number, task: number, id: number): void {
  // The buffers of this phase were posted before it began, so they are here by now.
  const posted = Atomics.load(work, WORK.posted);
  for (let m = posted === read ? undefined : receiveMessageOnPort(port); m !== undefined; m = receiveMessageOnPort(port)) {
    const message = m.message as WorkerMessage;
    if ('lanes' in message) buffers = message.lanes;
    else scan = message.scan;
  }
  read = posted;
  if (kind === PHASE_SCAN) {
    if (scan === null) throw new Error('no scan buffers before a build');
    scanChunk(scan, task);
    return;
  }
  if (buffers === null) throw new Error('no buffers before the first phase');
  if (kind === PHASE_PLAN) plan(buffers, task);
  else if (kind === PHASE_GATHER) gather(buffers, task);
  else if (task < lanes) {
    sweep(buffers, task);
    markSwept(swept, task, id);
  } else if (awaitSwept(swept, work, task - lanes, id)) finish(buffers, task - lanes);
}

let seen = 0;
for (;;) {
  Atomics.wait(work, WORK.seq, seen);
  seen = Atomics.load(work, WORK.seq);
  if (Atomics.load(work, WORK.stop) !== 0) break;
  const id = Atomics.load(work, WORK.phaseId);
  const kind = Atomics.load(work, WORK.kind);
  const tasks = phaseTasks(kind, lanes);
  // A phase read late (a newer one began meanwhile) fails every claim: nothing runs on a stale kind.
  for (let task = claimLane(work, id, tasks); task >= 0; task = claimLane(work, id, tasks)) {
    try {
      run(kind, task, id);
    } catch (error) {
      port.postMessage(error instanceof Error ? (error.stack ?? error.message) : String(error));
      Atomics.store(work, WORK.failed, 1);
      for (let l = 0; l < lanes; l++) Atomics.notify(swept, l); // whoever waits for a lane sees the failure
    }
    Atomics.add(work, WORK.byWorkers, 1);
    Atomics.add(work, WORK.done, 1);
    Atomics.notify(work, WORK.done);
  }
}
