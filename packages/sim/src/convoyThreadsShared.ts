// What ThreadedConvoySwarm (convoyThreads.ts) and its worker threads (convoyLaneWorker.ts) share:
// the layout of the control words and parameters, and the buffers a worker sweeps.

/** Int32 control words of one worker (a SharedArrayBuffer of CONTROL.size words). */
export const CONTROL = { seq: 0, done: 1, phase: 2, stop: 3, failed: 4, size: 5 } as const;

/** Float64 parameters of a finish phase. */
export const PARAM = { dt: 0, maxAccel: 1, maxSpeed: 2, size: 3 } as const;

export const PHASE_SWEEP = 0;
export const PHASE_FINISH = 1;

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
