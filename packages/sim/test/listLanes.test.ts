import { describe, expect, it } from 'vitest';
import { DEFAULT_CONVOY_GAINS, DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { type LanePlan, gatherSpill, laneBounds, planLaneSpill, planSpill, reduceSpill, reduceSpillInto, spillRegions } from '../src/listLanes';
import { RECORD, gatherChecked, gatherRecords, sweepList } from '../src/listSweep';
import { DISPLACEMENT_BOX, NeighbourList, mergeBoxes, scanChunk } from '../src/neighbourList';
import { pairConstants } from '../src/pairSweep';
import { Rng } from '../src/rng';

// The pieces a lane runs on its own: the spill added lane by lane gives reduceSpill's sums bit for
// bit, and the displacement boxes the lanes take while they copy the agents give the list the
// same reuse decisions as its own test.

function scatter(rng: Rng, n: number, extent: number): { pos: Float64Array; vel: Float64Array } {
  const pos = new Float64Array(3 * n);
  const vel = new Float64Array(3 * n);
  for (let i = 0; i < n; i++) {
    pos[3 * i] = rng.range(-extent, extent);
    pos[3 * i + 1] = rng.range(-extent, extent);
    pos[3 * i + 2] = rng.range(100, 200);
    for (let d = 0; d < 3; d++) vel[3 * i + d] = rng.range(-5, 5);
  }
  return { pos, vel };
}

describe('list lanes', () => {
  it('adding the spill lane by lane gives the sums of reduceSpill bit for bit', () => {
    const rng = new Rng(61);
    const n = 1500;
    const { pos, vel } = scatter(rng, n, 1500);
    const list = new NeighbourList(250, 6.25);
    const scan = list.beginBuild(pos, n, 1);
    scanChunk(scan, 0);
    list.endBuild();
    const k = pairConstants(DEFAULT_CONVOY_PARAMS, DEFAULT_CONVOY_GAINS, false);
    for (const lanes of [2, 5, 9]) {
      const plan: LanePlan = { laneStart: new Int32Array(lanes + 1), spillStart: new Int32Array(lanes + 1), spillEnd: new Int32Array(lanes), spillTarget: new Int32Array(0) };
      laneBounds(list.start, n, lanes, plan.laneStart);
      const room = spillRegions(scan.runStart, scan.eastEnd, scan.northEnd, scan.runs, plan.laneStart, lanes, plan.spillStart);
      plan.spillTarget = new Int32Array(room);
      const offsets = new Int32Array(list.pairs);
      planSpill(list.partner, list.start, n, lanes, plan, offsets, new Int32Array(n), new Int32Array(n));
      // lanes planned on their own, in reverse order, with scratch left over from the others: the same plan
      const again = new Int32Array(list.pairs);
      const planAgain: LanePlan = { ...plan, spillEnd: new Int32Array(lanes), spillTarget: new Int32Array(room) };
      const mark = new Int32Array(n).fill(3);
      const spillOf = new Int32Array(n);
      for (let l = lanes - 1; l >= 0; l--) planLaneSpill(list.partner, list.start, n, planAgain, l, again, mark, spillOf);
      expect(Array.from(again)).toEqual(Array.from(offsets));
      expect(Array.from(planAgain.spillEnd)).toEqual(Array.from(plan.spillEnd));
      let count = 0;
      for (let l = 0; l < lanes; l++) {
        expect(plan.spillEnd[l]).toBeLessThanOrEqual(plan.spillStart[l + 1]); // within the lane's region
        count += plan.spillEnd[l] - plan.spillStart[l];
      }
      expect(count).toBeGreaterThan(0);
      const rec = new Float64Array(RECORD * (n + room));
      for (let l = 0; l < lanes; l++) {
        gatherRecords(pos, vel, list.order, plan.laneStart[l], plan.laneStart[l + 1], rec);
        gatherSpill(pos, vel, list.order, plan.spillTarget, plan.spillStart[l], plan.spillEnd[l], n, rec);
        sweepList(rec, k, offsets, list.start, plan.laneStart[l], plan.laneStart[l + 1]);
      }
      const whole = Float64Array.from(rec);
      reduceSpill(whole, plan, lanes, n);
      // lanes in reverse order: each lane's additions depend on nothing but the spill records
      const byLane = Float64Array.from(rec);
      for (let l = lanes - 1; l > 0; l--) reduceSpillInto(byLane, plan, l, n, plan.laneStart[l], plan.laneStart[l + 1]);
      let differing = 0;
      for (let m = 0; m < RECORD * n; m++) if (!Object.is(whole[m], byLane[m])) differing++;
      expect(differing).toBe(0);
    }
  });

  it('the lanes\' displacement boxes give the reuse decisions of the list\'s own test', () => {
    const rng = new Rng(62);
    const n = 600;
    const { pos, vel } = scatter(rng, n, 1000);
    const own = new NeighbourList(250, 20);
    const laned = new NeighbourList(250, 20);
    own.update(pos, n);
    laned.rebuild(pos, n);
    const buildPos = Float64Array.from(pos);
    const lanes = 4;
    const laneStart = new Int32Array(lanes + 1);
    laneBounds(laned.start, n, lanes, laneStart);
    const rec = new Float64Array(RECORD * n);
    const boxes = new Float64Array(DISPLACEMENT_BOX * lanes);
    const box = new Float64Array(DISPLACEMENT_BOX);
    const moved = Float64Array.from(pos);
    const decisions: boolean[] = [];
    for (let t = 0; t < 40; t++) {
      // the whole group drifts far; each point wanders a little more every time
      for (let i = 0; i < n; i++) {
        moved[3 * i] = pos[3 * i] + 500 * t + rng.range(-0.3, 0.3) * t;
        moved[3 * i + 1] = pos[3 * i + 1] - 200 * t + rng.range(-0.3, 0.3) * t;
        moved[3 * i + 2] = pos[3 * i + 2] + rng.range(-0.1, 0.1) * t;
      }
      for (let l = 0; l < lanes; l++) gatherChecked(moved, vel, buildPos, laned.order, laneStart[l], laneStart[l + 1], rec, boxes, DISPLACEMENT_BOX * l);
      mergeBoxes(boxes, lanes, box);
      const reuse = laned.reusable(moved, n, box);
      // the list's own test on a list that is never rebuilt: the same build, the same positions
      expect(own.update(moved, n)).toBe(!reuse);
      if (!reuse) own.rebuild(pos, n); // back to the common build
      decisions.push(reuse);
    }
    expect(decisions.filter((d) => d).length).toBeGreaterThan(5);
    expect(decisions.filter((d) => !d).length).toBeGreaterThan(5);
    // a NaN escapes every comparison of a box, not its sum: the list is not reused
    moved.set(pos);
    moved[3 * 11 + 1] = Number.NaN;
    for (let l = 0; l < lanes; l++) gatherChecked(moved, vel, buildPos, laned.order, laneStart[l], laneStart[l + 1], rec, boxes, DISPLACEMENT_BOX * l);
    mergeBoxes(boxes, lanes, box);
    expect(laned.reusable(moved, n, box)).toBe(false);
    expect(laned.reusable(pos, n - 1, box)).toBe(false); // another count
  });
});
