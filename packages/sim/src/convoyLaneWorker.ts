import { type MessagePort, receiveMessageOnPort, workerData } from 'node:worker_threads';
import { gatherSpill } from './listLanes';
import { type FinishConstants, finishAndIntegrate, gatherRecords, sweepList } from './listSweep';
import type { PairConstants } from './pairSweep';
import { CONTROL, type LaneBuffers, PARAM, PHASE_SWEEP } from './convoyThreadsShared';

// One worker thread of ThreadedConvoySwarm (convoyThreads.ts): it runs its lanes of each phase when
// the control word's sequence moves on, and reports the sequence back. It blocks in Atomics.wait
// between phases and never returns to its event loop; buffers arrive on its port and are read
// synchronously (receiveMessageOnPort) when it wakes. The main thread unrefs it, so a process whose
// swarm is never closed still exits.

interface Init {
  control: Int32Array;
  params: Float64Array;
  port: MessagePort;
  k: PairConstants;
  fk: FinishConstants;
  /** The lanes this thread runs. */
  lanes: number[];
}

const { control, params, port, k, fk, lanes } = workerData as Init;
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

let seen = 0;
for (;;) {
  Atomics.wait(control, CONTROL.seq, seen);
  seen = Atomics.load(control, CONTROL.seq);
  if (Atomics.load(control, CONTROL.stop) !== 0) break;
  try {
    for (let m = receiveMessageOnPort(port); m !== undefined; m = receiveMessageOnPort(port)) buffers = m.message as LaneBuffers;
    if (buffers === null) throw new Error('no buffers before the first phase');
    const phase = Atomics.load(control, CONTROL.phase);
    for (const l of lanes) {
      if (phase === PHASE_SWEEP) sweep(buffers, l);
      else finish(buffers, l);
    }
  } catch (error) {
    port.postMessage(error instanceof Error ? (error.stack ?? error.message) : String(error));
    Atomics.store(control, CONTROL.failed, 1);
  }
  Atomics.store(control, CONTROL.done, seen);
  Atomics.notify(control, CONTROL.done);
}
