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
  /** Lane l's spill region is [spillStart[l], spillStart[l + 1]) (record n + index), its spill records [spillStart[l], spillEnd[l]). */
  spillStart: Int32Array;
  spillEnd: Int32Array;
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

/**
 * Fixed spill regions, so that lanes can be planned independently: lane l's spill records are
 * [spillStart[l], spillStart[l] + room), room being the slots past its end that its slots'
 * candidates reach (a slot's partners lie before the larger of its run's eastEnd and northEnd:
 * CellList). Fills spillStart[0 .. lanes]; returns the room of all lanes.
 */
export function spillRegions(runStart: Int32Array, eastEnd: Int32Array, northEnd: Int32Array, runs: number, laneStart: Int32Array, lanes: number, spillStart: Int32Array): number {
  let total = 0;
  let r = 0;
  for (let l = 0; l < lanes; l++) {
    spillStart[l] = total;
    const s0 = laneStart[l];
    const s1 = laneStart[l + 1];
    while (r < runs && runStart[r + 1] <= s0) r++;
    let reach = s1;
    for (let q = r; q < runs && runStart[q] < s1; q++) reach = Math.max(reach, eastEnd[q], northEnd[q]);
    total += reach - s1;
  }
  spillStart[lanes] = total;
  return total;
}

/**
 * Plans lane l: the record offsets of its listed partners (into `offsets`), a partner past the
 * lane's end pointing at a spill record of the lane's region (spillRegions), numbered in order of
 * first appearance; fills spillTarget there and spillEnd[l]. `mark` and `spillOf` (n entries each,
 * scratch of the thread that plans) map a slot to its spill record. Lanes touch disjoint parts of
 * `offsets`, `spillTarget` and `spillEnd`, so they may be planned in any order, on any thread.
 */
export function planLaneSpill(partner: Int32Array, start: Int32Array, n: number, plan: LanePlan, l: number, offsets: Int32Array, mark: Int32Array, spillOf: Int32Array): void {
  const { laneStart, spillStart, spillTarget } = plan;
  const end = laneStart[l + 1];
  let count = spillStart[l];
  mark.fill(-1, end, Math.min(n, end + spillStart[l + 1] - count)); // every slot the lane's spill can name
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
  plan.spillEnd[l] = count;
}

/** planLaneSpill for every lane, in order. */
export function planSpill(partner: Int32Array, start: Int32Array, n: number, lanes: number, plan: LanePlan, offsets: Int32Array, mark: Int32Array, spillOf: Int32Array): void {
  for (let l = 0; l < lanes; l++) planLaneSpill(partner, start, n, plan, l, offsets, mark, spillOf);
}

/** Copies the state of spill records [k0, k1) from their slots' agents and clears their sums (records after the n slots). */
export function gatherSpill(pos: Float64Array, vel: Float64Array, order: Int32Array, spillTarget: Int32Array, k0: number, k1: number, n: number, rec: Float64Array): void {
  for (let k = k0; k < k1; k++) writeRecord(pos, vel, order[spillTarget[k]], rec, RECORD * (n + k));
}

/** Adds every spill record's sums and n_i into its slot's record, in spill order (lane by lane). */
export function reduceSpill(rec: Float64Array, plan: LanePlan, lanes: number, n: number): void {
  const { spillStart, spillEnd, spillTarget } = plan;
  for (let l = 0; l < lanes; l++) {
    for (let k = spillStart[l]; k < spillEnd[l]; k++) {
      const t = RECORD * spillTarget[k];
      const o = RECORD * (n + k);
      rec[t + REC_N] += rec[o + REC_N];
      for (let m = REC_SUMS; m < RECORD; m++) rec[t + m] += rec[o + m];
    }
  }
}

/**
 * reduceSpill for lane l's slots [t0, t1) alone: adds the spill records of lanes 0 .. l - 1 (only
 * earlier lanes credit a lane's slots) that stand for one of them, in spill order. Each slot gets
 * the same additions in the same order as from reduceSpill, so the sums are the same bit for bit;
 * a lane can then be finished as soon as it and the lanes before it have swept.
 */
export function reduceSpillInto(rec: Float64Array, plan: LanePlan, l: number, n: number, t0: number, t1: number): void {
  const { spillStart, spillEnd, spillTarget } = plan;
  for (let m = 0; m < l; m++) {
    for (let k = spillStart[m], k1 = spillEnd[m]; k < k1; k++) {
      const j = spillTarget[k];
      if (j < t0 || j >= t1) continue;
      const t = RECORD * j;
      const o = RECORD * (n + k);
      rec[t + REC_N] += rec[o + REC_N];
      for (let q = REC_SUMS; q < RECORD; q++) rec[t + q] += rec[o + q];
    }
  }
}
