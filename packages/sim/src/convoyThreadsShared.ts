import type { ScanBuffers } from './neighbourList';

// What ThreadedConvoySwarm (convoyThreads.ts) and its worker threads (convoyLaneWorker.ts) share:
// the layout of the work words and parameters, the lane-claiming protocol, and the buffers a
// worker sweeps.

/**
 * Int32 words shared by the caller and every worker. SEQ wakes the workers; a phase is numbered
 * (PHASE_ID) and has a KIND; NEXT holds (phase id << 8) + the next unclaimed task (at most
 * 2 MAX_LANES = 128 of them), so a claim made for a phase that is over fails; DONE counts the tasks
 * finished in the current phase; BY_WORKERS the tasks the workers ran; POSTED the messages posted
 * to the workers so far (a worker reads its port only when that changed).
 */
export const WORK = { seq: 0, phaseId: 1, kind: 2, next: 3, done: 4, stop: 5, failed: 6, byWorkers: 7, posted: 8, size: 9 } as const;

/** Float64 parameters of a finish phase. */
export const PARAM = { dt: 0, maxAccel: 1, maxSpeed: 2, size: 3 } as const;

/** Phase kinds: the lanes' gather (tasks 0 .. lanes - 1: lane t); their sweep and finish (tasks 0 .. 2 lanes - 1: sweep lane t, then finish lane t - lanes). */
export const PHASE_GATHER = 0;
export const PHASE_STEP = 1;
/** A build of the neighbour list: tasks 0 .. lanes - 1, chunk t of its scan (NeighbourList.beginBuild). */
export const PHASE_SCAN = 2;
/** After a build: tasks 0 .. lanes - 1, lane t's partner offsets and spill records (planLaneSpill). */
export const PHASE_PLAN = 3;

/** Tasks of a phase of that kind. */
export function phaseTasks(kind: number, lanes: number): number {
  return kind === PHASE_STEP ? 2 * lanes : lanes;
}

/** What the caller posts to a worker before a phase that needs it: the lanes' buffers after a replan, a build's scan buffers. */
export type WorkerMessage = { lanes: LaneBuffers } | { scan: ScanBuffers };

/** How long a thread waits for a lane's sweep before it gives up (the first step includes the workers' start). */
export const WAIT_LIMIT_MS = 60_000;
export const WAIT_SLICE_MS = 100;

/** Records that lane `lane` has swept in phase `id` and wakes whoever waits for it. */
export function markSwept(swept: Int32Array, lane: number, id: number): void {
  Atomics.store(swept, lane, id);
  Atomics.notify(swept, lane);
}

/**
 * Waits until lanes 0 .. lane have swept in phase `id` (only they credit lane's slots, so it can
 * be finished then). False when a thread failed meanwhile (its lanes never report); throws after
 * WAIT_LIMIT_MS. Every earlier task of the phase is claimed already (claims go in order), so the
 * wait is for work under way.
 */
export function awaitSwept(swept: Int32Array, work: Int32Array, lane: number, id: number): boolean {
  for (let m = 0; m <= lane; m++) {
    let waited = 0;
    for (;;) {
      const v = Atomics.load(swept, m);
      if (v === id) break;
      if (Atomics.load(work, WORK.failed) !== 0) return false;
      if (Atomics.wait(swept, m, v, WAIT_SLICE_MS) === 'timed-out' && (waited += WAIT_SLICE_MS) >= WAIT_LIMIT_MS) {
        throw new Error(`ThreadedConvoySwarm: lane ${m} did not sweep within ${WAIT_LIMIT_MS} ms`);
      }
    }
  }
  return true;
}

/** Phase ids wrap below 2^23, so (id << 8) + lane stays a positive int32. */
export const PHASE_ID_MASK = 0x7fffff;

/**
 * Claims the next task of phase `id` (the caller's or a worker's): the task, or -1 when every task
 * is taken or the phase is over.
 */
export function claimLane(work: Int32Array, id: number, tasks: number): number {
  for (;;) {
    const v = Atomics.load(work, WORK.next);
    if (v >>> 8 !== id) return -1;
    const lane = v & 0xff;
    if (lane >= tasks) return -1;
    if (Atomics.compareExchange(work, WORK.next, v, v + 1) === v) return lane;
  }
}

/** The arrays the lanes work on, all over SharedArrayBuffers; sent again whenever one is replaced. */
export interface LaneBuffers {
  n: number;
  pos: Float64Array;
  vel: Float64Array;
  /** Positions as of the list's build, and the lanes' displacement boxes. */
  buildPos: Float64Array;
  boxes: Float64Array;
  acc: Float64Array;
  lref: Float64Array;
  records: Float64Array;
  offsets: Int32Array;
  order: Int32Array;
  slotStart: Int32Array;
  laneStart: Int32Array;
  spillStart: Int32Array;
  spillEnd: Int32Array;
  spillTarget: Int32Array;
}
