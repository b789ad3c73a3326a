// The convoy step (ConvoySwarm, ThreadedConvoySwarm) as it was before the step was cut into a gather
// phase with the validity boxes, lanes finished as they come, builds on the threads and skipped
// partners: kept only as the same-run baseline of bench/convoy-step.ts. Do not import it elsewhere.

import { type MessagePort, receiveMessageOnPort, workerData } from 'node:worker_threads';
import { gatherSpill } from './listLanes';
import { type FinishConstants, finishAndIntegrate, gatherRecords, sweepList } from './listSweep';
import type { PairConstants } from '../../../packages/sim/src/pairSweep';
import { type LaneBuffers, PARAM, PHASE_SWEEP, WORK, claimLane } from './convoyThreadsShared';

// One worker thread of ThreadedConvoySwarm (convoyThreads.ts). Woken through WORK.seq, it claims
// lanes of the current phase until none is left (claimLane), runs each, and counts it in WORK.done.
// It blocks in Atomics.wait between phases and never returns to its event loop; buffers arrive on
// its port and are read synchronously (receiveMessageOnPort) before each lane. The caller unrefs it,
// so a process whose swarm is never closed still exits.

interface Init {
  work: Int32Array;
  params: Float64Array;
  port: MessagePort;
  k: PairConstants;
  fk: FinishConstants;
  lanes: number;
}

const { work, params, port, k, fk, lanes } = workerData as Init;
let buffers: LaneBuffers | null = null;

function sweep(b: LaneBuffers, l: number): void {
  const s0 = b.laneStart[l];
  const s1 = b.laneStart[l + 1];
  gatherRecords(b.pos, b.vel, b.order, s0, s1, b.records);
  gatherSpill(b.pos, b.vel, b.order, b.spillTarget, b.spillStart[l], b.spillStart[l + 1], b.n, b.records);
  sweepList(b.records, k, b.offsets, b.slotStart, s0, s1);
}

function finish(b: LaneBuffers, l: number): void {
  fk.maxAccel = params[PARAM.maxAccel];
  fk.maxSpeed = params[PARAM.maxSpeed];
  finishAndIntegrate(b.records, b.order, b.laneStart[l], b.laneStart[l + 1], fk, b.lref, params[PARAM.dt], b.pos, b.vel, b.acc);
}

function run(kind: number, lane: number): void {
  // The buffers of this phase were posted before it began, so they are here by now.
  for (let m = receiveMessageOnPort(port); m !== undefined; m = receiveMessageOnPort(port)) buffers = m.message as LaneBuffers;
  if (buffers === null) throw new Error('no buffers before the first phase');
  if (kind === PHASE_SWEEP) sweep(buffers, lane);
  else finish(buffers, lane);
}

let seen = 0;
for (;;) {
  Atomics.wait(work, WORK.seq, seen);
  seen = Atomics.load(work, WORK.seq);
  if (Atomics.load(work, WORK.stop) !== 0) break;
  const id = Atomics.load(work, WORK.phaseId);
  const kind = Atomics.load(work, WORK.kind);
  // A phase read late (a newer one began meanwhile) fails every claim: nothing runs on a stale kind.
  for (let lane = claimLane(work, id, lanes); lane >= 0; lane = claimLane(work, id, lanes)) {
    try {
      run(kind, lane);
    } catch (error) {
      port.postMessage(error instanceof Error ? (error.stack ?? error.message) : String(error));
      Atomics.store(work, WORK.failed, 1);
    }
    Atomics.add(work, WORK.byWorkers, 1);
    Atomics.add(work, WORK.done, 1);
    Atomics.notify(work, WORK.done);
  }
}
