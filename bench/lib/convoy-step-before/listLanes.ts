// The convoy step (ConvoySwarm, ThreadedConvoySwarm) as it was before the step was cut into a gather
// phase with the validity boxes, lanes finished as they come, builds on the threads and skipped
// partners: kept only as the same-run baseline of bench/convoy-step.ts. Do not import it elsewhere.

import { RECORD, REC_N, REC_SUMS, writeRecord } from './listSweep';

// The list sweep cut into lanes: contiguous ranges of slots that can be swept at the same time
// (ConvoySwarm's `lanes`; ThreadedConvoySwarm runs them on worker threads). A slot's listed partners
// are later slots (neighbourList.ts), so a lane credits pair terms to its own slots and to slots
// past its end. Those partners are read from and credited to spill records of the lane's own
// (copies of the partner's state after the slot records), so a lane writes only its own slots and
// its own spill, and reads only what it gathered itself. After every lane has swept, reduceSpill
// adds each spill record into its slot, in spill order. Everything here depends on the list and the
// lane count only, never on which thread runs a lane: a lane count gives the same numbers bit for
// bit however its lanes are scheduled. One lane has no spill: the plain sweep.

/** Lane bounds and spill records of one neighbour list. */
export interface LanePlan {
  /** Lane l holds slots [laneStart[l], laneStart[l + 1]). */
  laneStart: Int32Array;
  /** Lane l's spill records are [spillStart[l], spillStart[l + 1]) (record n + index). */
  spillStart: Int32Array;
  /** The slot each spill record stands for. */
  spillTarget: Int32Array;
}

/** Cuts slots [0, n) into `lanes` ranges of about equal listed pairs (start: the list's CSR starts). */
export function laneBounds(start: Int32Array, n: number, lanes: number, laneStart: Int32Array): void {
  const pairs = start[n];
  laneStart[0] = 0;
  let s = 0;
  for (let l = 1; l < lanes; l++) {
    const target = Math.floor((pairs * l) / lanes);
    while (s < n && start[s] < target) s++;
    laneStart[l] = s;
  }
  laneStart[lanes] = n;
}

/** Most spill records the lanes of laneStart can need: each lane, the slots past its end. */
export function spillBound(laneStart: Int32Array, lanes: number, n: number): number {
  let bound = 0;
  for (let l = 0; l < lanes; l++) bound += n - laneStart[l + 1];
  return bound;
}

/**
 * Record offsets of the listed partners (into `offsets`), a partner past its lane's end pointing at
 * a spill record of that lane; fills spillStart and spillTarget (long enough: spillBound). `mark`
 * (n entries, scratch) and `spillOf` (n entries) map a slot to its spill record in the lane being
 * planned. Returns the number of spill records.
 */
export function planSpill(partner: Int32Array, start: Int32Array, n: number, lanes: number, plan: LanePlan, offsets: Int32Array, mark: Int32Array, spillOf: Int32Array): number {
  const { laneStart, spillStart, spillTarget } = plan;
  mark.fill(-1, 0, n);
  let count = 0;
  for (let l = 0; l < lanes; l++) {
    spillStart[l] = count;
    const end = laneStart[l + 1];
    for (let p = start[laneStart[l]], p1 = start[end]; p < p1; p++) {
      const j = partner[p];
      if (j < end) {
        offsets[p] = RECORD * j;
        continue;
      }
      if (mark[j] !== l) {
        mark[j] = l;
        spillOf[j] = count;
        spillTarget[count++] = j;
      }
      offsets[p] = RECORD * (n + spillOf[j]);
    }
  }
  spillStart[lanes] = count;
  return count;
}

/** Copies the state of spill records [k0, k1) from their slots' agents and clears their sums (records after the n slots). */
export function gatherSpill(pos: Float64Array, vel: Float64Array, order: Int32Array, spillTarget: Int32Array, k0: number, k1: number, n: number, rec: Float64Array): void {
  for (let k = k0; k < k1; k++) writeRecord(pos, vel, order[spillTarget[k]], rec, RECORD * (n + k));
}

/** Adds every spill record's sums and n_i into its slot's record, in spill order. */
export function reduceSpill(rec: Float64Array, spillTarget: Int32Array, count: number, n: number): void {
  for (let k = 0; k < count; k++) {
    const t = RECORD * spillTarget[k];
    const o = RECORD * (n + k);
    rec[t + REC_N] += rec[o + REC_N];
    for (let m = REC_SUMS; m < RECORD; m++) rec[t + m] += rec[o + m];
  }
}
