// The convoy step (ConvoySwarm, ThreadedConvoySwarm) as it was before the step was cut into a gather
// phase with the validity boxes, lanes finished as they come, builds on the threads and skipped
// partners: kept only as the same-run baseline of bench/convoy-step.ts. Do not import it elsewhere.

// What ThreadedConvoySwarm (convoyThreads.ts) and its worker threads (convoyLaneWorker.ts) share:
// the layout of the work words and parameters, the lane-claiming protocol, and the buffers a
// worker sweeps.

/**
 * Int32 words shared by the caller and every worker. SEQ wakes the workers; a phase is numbered
 * (PHASE_ID) and has a KIND; NEXT holds (phase id << 8) + the next unclaimed lane, so a claim made
 * for a phase that is over fails; DONE counts the lanes finished in the current phase.
 */
export const WORK = { seq: 0, phaseId: 1, kind: 2, next: 3, done: 4, stop: 5, failed: 6, byWorkers: 7, size: 8 } as const;

/** Float64 parameters of a finish phase. */
export const PARAM = { dt: 0, maxAccel: 1, maxSpeed: 2, size: 3 } as const;

export const PHASE_SWEEP = 0;
export const PHASE_FINISH = 1;

/** Phase ids wrap below 2^23, so (id << 8) + lane stays a positive int32. */
export const PHASE_ID_MASK = 0x7fffff;

/**
 * Claims the next lane of phase `id` (the caller's or a worker's): the lane, or -1 when every lane
 * is taken or the phase is over.
 */
export function claimLane(work: Int32Array, id: number, lanes: number): number {
  for (;;) {
    const v = Atomics.load(work, WORK.next);
    if (v >>> 8 !== id) return -1;
    const lane = v & 0xff;
    if (lane >= lanes) return -1;
    if (Atomics.compareExchange(work, WORK.next, v, v + 1) === v) return lane;
  }
}

/** The arrays the lanes work on, all over SharedArrayBuffers; sent again whenever one is replaced. */
export interface LaneBuffers {
  n: number;
  pos: Float64Array;
  vel: Float64Array;
  acc: Float64Array;
  lref: Float64Array;
  records: Float64Array;
  offsets: Int32Array;
  order: Int32Array;
  slotStart: Int32Array;
  laneStart: Int32Array;
  spillStart: Int32Array;
  spillTarget: Int32Array;
}
