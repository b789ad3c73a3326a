import { z } from 'zod';
import { type ConvoyParams, ConvoyComms, type Vec3, VehicleType } from '@cam/protocol';
import { convoyGraphProblem, fillZeta } from './convoyGraph';
import { DISPLACEMENT_BOX, NeighbourList, type ScanBuffers, mergeBoxes, scanChunk } from './neighbourList';
import { ConvoyLinks, type LinkStats, type ResolvedComms, resolveComms } from './comms';
import { type ConvoyGains, ConvoyRole, DEFAULT_CONVOY_GAINS, SUM_STRIDE, cohesionRadius, finishAcceleration } from './convoy';
import { type LanePlan, gatherSpill, laneBounds, planSpill, reduceSpill, reduceSpillInto, spillRegions } from './listLanes';
import { type FinishConstants, RECORD, finishAndIntegrate, gatherChecked, partnerOffsets, scatterSums, sweepList } from './listSweep';
import { type PairConstants, type PairFrame, addLink, addOneSided, pairConstants, sweepPairs } from './pairSweep';
import { type RouteProgress, routeVelocity } from './route';
import { check } from './validation';

// A whole convoy in flat typed arrays, stepped in one pass: the large-N form of the model (the
// benchmark, scale tests). Agent 0 leads along `route`. Vehicle limits are a plain acceleration and
// speed bound here; AgentHost runs the full vehicle models. A step allocates nothing (a rebuild of
// the neighbour list may grow its arrays).
//
// Each pair within sigma is evaluated once and credited to both agents (the pair terms are
// antisymmetric). Pairs come from a neighbour list (neighbourList.ts: the pairs within sigma + skin,
// from a cell list with cell sigma + skin, reused across steps until some pair may have closed in by
// the skin), swept over cell-sorted slot records (listSweep.ts), optionally cut into lanes
// (listLanes.ts) that ThreadedConvoySwarm (convoyThreads.ts) runs on worker threads; naive, from
// all i < j.
//
// With a communication model (`comms`, non-zero) no pair term is shared: each receiver sees each
// neighbour through its own link (comms.ts), delayed, lost, rate-limited, noisy or out of range, so
// every receiver evaluates its own terms on its own view. The links are the ones an AgentHost
// builds for a plan with the same id, members and model (agents named '0', '1', ...): the same seeds,
// the same traces. That path costs O(n^2) per step (every link is stepped); the zero model keeps
// the shared-pair path above, bit for bit.

/** Most agents a ConvoySwarm with a communication model may have (it keeps n^2 links). */
export const MAX_COMMS_AGENTS = 512;

export interface ConvoySwarmOptions {
  n: number;
  params: ConvoyParams;
  gains?: Partial<ConvoyGains>;
  route: Vec3[];
  speed: number;
  /** Acceleration and speed bounds, m/s^2 and m/s. */
  maxAccel: number;
  maxSpeed: number;
  /** Exact phi instead of the table (error below PHI_TABLE_ERROR): slower, for checks against convoyRhs. */
  exactPhi?: boolean;
  /** The links between members (see comms.ts); absent or zero: perfect links. */
  comms?: ConvoyComms;
  /** The convoy id the link seeds derive from, as an AgentHost plan's id (default 'swarm'). */
  convoyId?: string;
  /** Vehicle type of every receiver, for `comms.byType` (default 'vtol'). */
  type?: VehicleType;
  /** Received states older than this are not used, seconds (default 5, as AgentHost's `staleAfter`). */
  staleAfter?: number;
  /**
   * Skin of the neighbour list, metres (default sigma / 40): the list holds the pairs within
   * sigma + skin and is reused until some pair may have closed in by the skin. 0 rebuilds every step.
   */
  skin?: number;
  /**
   * Lanes of the list sweep (listLanes.ts, default 1): contiguous slot ranges swept independently,
   * so that ThreadedConvoySwarm can run them on worker threads. The result depends on the lane
   * count (the order in which terms are summed), never on the threads that run the lanes.
   */
  lanes?: number;
}

/** Most lanes a ConvoySwarm may be cut into. */
export const MAX_LANES = 64;

const CommsOptions = z.object({ comms: ConvoyComms, staleAfter: z.number().positive().max(3600), type: VehicleType });

export class ConvoySwarm {
  readonly n: number;
  readonly pos: Float64Array;
  readonly vel: Float64Array;
  protected readonly acc: Float64Array;
  private readonly sums: Float64Array;
  private readonly ref = new Float64Array(6);
  private readonly rv = new Float64Array(3);
  private readonly lead = new Float64Array(3);
  private readonly list: NeighbourList;
  /** Slot records of the list sweep (listSweep.ts), then the lanes' spill records (listLanes.ts). */
  protected records: Float64Array;
  /** The list's partners as record offsets (a partner past its lane's end: its spill record). */
  protected offsets: Int32Array;
  /** The list's slot order and CSR starts as of its last build (copies the lanes share). */
  protected readonly order: Int32Array;
  protected readonly slotStart: Int32Array;
  protected readonly lanes: number;
  protected readonly plan: LanePlan;
  /** Positions as of the list's last build (agent order), and each lane's box of the displacements since. */
  protected readonly buildPos: Float64Array;
  protected readonly boxes: Float64Array;
  private readonly box = new Float64Array(DISPLACEMENT_BOX);
  /** Scratch of planLaneSpill on the caller's thread. */
  protected readonly mark: Int32Array;
  protected readonly spillOf: Int32Array;
  private readonly frame: PairFrame;
  private readonly progress: RouteProgress = { segment: 0 };
  private readonly gains: ConvoyGains;
  /** Constants of the pair terms (params and gains are fixed at construction). */
  protected readonly k: PairConstants;
  private readonly cohesion: number;
  /** Constants of finishAndIntegrate (the list path without a graph). */
  protected readonly fk: FinishConstants;
  /** Leader position and velocity, route velocity: the reference of finishAndIntegrate. */
  protected readonly lref: Float64Array;
  private readonly names: string[] | null = null;
  private readonly zeta: Uint8Array | null = null;
  /** The communication model (null: perfect links, the shared-pair path). */
  private readonly comms: ConvoyComms | null = null;
  private links: ConvoyLinks | null = null;
  private linksDt = 0;
  private tick = 0;
  private readonly ids: string[] = [];
  private vPos = new Float64Array(0);
  private vVel = new Float64Array(0);
  private vSeen = new Int32Array(0);

  constructor(readonly options: ConvoySwarmOptions) {
    const n = options.n;
    if (!Number.isInteger(n) || n < 1) throw new Error(`ConvoySwarm: n must be a positive integer, got ${n}`);
    this.n = n;
    const lanes = options.lanes ?? 1;
    if (!Number.isInteger(lanes) || lanes < 1 || lanes > MAX_LANES) throw new Error(`ConvoySwarm: lanes must be an integer from 1 to ${MAX_LANES}, got ${lanes}`);
    this.lanes = lanes;
    this.pos = this.float64(3 * n);
    this.vel = this.float64(3 * n);
    this.acc = this.float64(3 * n);
    this.lref = this.float64(9);
    this.buildPos = this.float64(3 * n);
    this.boxes = this.float64(DISPLACEMENT_BOX * lanes);
    this.order = this.int32(n);
    this.slotStart = this.int32(n + 1);
    this.plan = { laneStart: this.int32(lanes + 1), spillStart: this.int32(lanes + 1), spillEnd: this.int32(lanes), spillTarget: this.int32(0) };
    this.offsets = this.int32(0);
    this.mark = new Int32Array(lanes > 1 ? n : 0);
    this.spillOf = new Int32Array(lanes > 1 ? n : 0);
    this.sums = new Float64Array(SUM_STRIDE * n);
    const sigma = options.params.sigma;
    const skin = options.skin ?? sigma / 40;
    if (!(skin >= 0 && skin <= sigma)) throw new Error(`ConvoySwarm: skin must be between 0 and sigma (${sigma}) m, got ${skin}`);
    this.list = new NeighbourList(sigma, skin, { float64: (length) => this.float64(length), int32: (length) => this.int32(length) });
    this.records = this.float64(RECORD * n);
    this.frame = {
      x: new Float64Array(n),
      y: new Float64Array(n),
      z: new Float64Array(n),
      vx: new Float64Array(n),
      vy: new Float64Array(n),
      vz: new Float64Array(n),
      id: new Int32Array(n),
      sums: new Float64Array(SUM_STRIDE * n),
      hits: new Int32Array(n),
    };
    this.gains = { ...DEFAULT_CONVOY_GAINS, ...options.gains };
    this.k = pairConstants(options.params, this.gains, options.exactPhi === true);
    this.cohesion = cohesionRadius(options.params, n);
    const g = this.gains;
    this.fk = {
      beta: options.params.beta,
      mean: options.params.coupling !== 'sum',
      kLeader: g.kLeader,
      kFollow: g.kFollow,
      kSpacing: g.kSpacing,
      kAltitude: g.kAltitude,
      kCohesion: g.kCohesion,
      cohesion: this.cohesion,
      maxAccel: options.maxAccel,
      maxSpeed: options.maxSpeed,
    };
    // params.graph: agents are named by index ('0', '1', ...) in edges, agent 0 leads, the chain runs
    // in index order. Graphs other than 'all' keep an n x n matrix and add each link on its own: for
    // studies and checks, not for scale.
    const graph = options.params.graph;
    if (graph && graph.kind !== 'all') {
      if (n > 4096) throw new Error(`ConvoySwarm: graph '${graph.kind}' needs n <= 4096, got ${n}`);
      this.names = Array.from({ length: n }, (_, i) => String(i));
      const problem = convoyGraphProblem(graph, this.names, '0', 'graph');
      if (problem) throw new Error(`ConvoySwarm: ${problem}`);
      this.zeta = new Uint8Array(n * n);
    }
    if (options.comms !== undefined) {
      const checked = check('ConvoySwarm', CommsOptions, { comms: options.comms, staleAfter: options.staleAfter ?? 5, type: options.type ?? 'vtol' });
      // zero for this swarm's type (every receiver's): nothing to simulate
      if (resolveComms(checked.comms, checked.type, 1) !== null) {
        if (n > MAX_COMMS_AGENTS) throw new Error(`ConvoySwarm: comms needs n <= ${MAX_COMMS_AGENTS}, got ${n}`);
        this.comms = checked.comms;
        this.ids = Array.from({ length: n }, (_, i) => String(i));
        this.vPos = new Float64Array(3 * n);
        this.vVel = new Float64Array(3 * n);
        this.vSeen = new Int32Array(n);
      }
    }
  }

  /** Arrays the lanes work on (ThreadedConvoySwarm puts them in shared memory). */
  protected float64(length: number): Float64Array {
    return new Float64Array(length);
  }

  protected int32(length: number): Int32Array {
    return new Int32Array(length);
  }

  /** What the links did so far (undefined: perfect links, nothing simulated). */
  linkStats(): LinkStats | undefined {
    return this.links?.stats();
  }

  /** Copies positions and velocities into the struct-of-arrays frame of the all-pairs sweep. */
  private gather(): void {
    const { n, pos, vel, frame } = this;
    const { x, y, z, vx, vy, vz, id } = frame;
    frame.sums.fill(0);
    for (let s = 0; s < n; s++) {
      const i = s;
      const o = 3 * i;
      x[s] = pos[o];
      y[s] = pos[o + 1];
      z[s] = pos[o + 2];
      vx[s] = vel[o];
      vy[s] = vel[o + 1];
      vz[s] = vel[o + 2];
      id[s] = i;
    }
  }

  /** Lanes of the list sweep (the `lanes` option). */
  get laneCount(): number {
    return this.lanes;
  }

  /** Builds of the neighbour list so far (a step that reused it built none). */
  get listBuilds(): number {
    return this.list.builds;
  }

  /** Pairs in the neighbour list (within sigma + skin at its last build). */
  get listedPairs(): number {
    return this.list.pairs;
  }

  /** Accelerations of the last step, before the acceleration bound, flat [ax0, ay0, az0, ...]. */
  get acceleration(): Float64Array {
    return this.acc;
  }

  /** One step of dt seconds. `naive` scans all pairs instead of using the neighbour list (same math). */
  step(dt: number, naive = false): void {
    const pos = this.pos;
    const { route, speed, maxAccel } = this.options;
    this.lead[0] = pos[0];
    this.lead[1] = pos[1];
    this.lead[2] = pos[2];
    routeVelocity(route, this.progress, this.lead, speed, Math.max(100, 4 * speed), 0.5 * maxAccel, this.rv);
    // Each loop below is a function of its own: V8 then optimises each on its own feedback (a long
    // loop inside step made it run from on-stack-replaced code that deoptimised on every call).
    if (this.comms) this.throughLinks(dt, this.k);
    else if (!naive && !this.zeta) {
      // the common path: records, sums, accelerations and the step in slot order, one pass each
      this.prepareList();
      this.finishList(dt);
      return;
    } else {
      if (naive) this.allPairSums();
      else this.listSums();
      if (this.zeta && this.names) this.graphSums();
      this.finish();
    }
    this.integrate(dt);
  }

  /** Pair sums over all pairs i < j: the O(n^2) reference. */
  private allPairSums(): void {
    const { n, frame, k } = this;
    this.gather();
    for (let i = 0; i < n; i++) sweepPairs(frame, k, i, i + 1, n, 0, 0);
    this.sums.set(frame.sums);
  }

  /** Pair sums over the neighbour list (rebuilt when it may miss a pair), back in agent order. */
  private listSums(): void {
    this.listSweep();
    scatterSums(this.records, this.order, this.n, this.sums);
  }

  /** The list path's pair sums, left in the slot records. */
  private listSweep(): void {
    this.prepareList();
    for (let l = 0; l < this.lanes; l++) this.sweepLane(l);
    if (this.lanes > 1) reduceSpill(this.records, this.plan, this.lanes, this.n);
  }

  /**
   * Every lane's slot and spill records, copied from the agents, with the list valid for them: the
   * copy also takes each lane's box of the displacements since the build, and when the merged box
   * says some pair may have closed in by the skin (or on the first step), the list is rebuilt and
   * the records copied again in its new order.
   */
  private prepareList(): void {
    const { pos, n, box } = this;
    this.gatherLanes();
    mergeBoxes(this.boxes, this.lanes, box);
    if (this.list.reusable(pos, n, box)) return;
    const chunks = this.buildChunks();
    const scan = this.list.beginBuild(pos, n, chunks);
    this.scanList(scan, chunks);
    this.list.endBuild();
    this.replan(scan);
    this.gatherLanes();
  }

  /** After a build of the list: its order and starts, the lanes, the partners as record offsets. */
  protected replan(scan: ScanBuffers): void {
    const { n, list, lanes, plan } = this;
    this.buildPos.set(this.pos.subarray(0, 3 * n)); // what the build saw
    this.order.set(list.order.subarray(0, n));
    this.slotStart.set(list.start.subarray(0, n + 1));
    const pairs = list.pairs;
    if (this.offsets.length < pairs) this.offsets = this.int32(pairs + (pairs >> 2));
    laneBounds(this.slotStart, n, lanes, plan.laneStart);
    if (lanes === 1) {
      this.offsets = partnerOffsets(list.partner, pairs, this.offsets);
      plan.spillStart[0] = 0;
      plan.spillStart[1] = 0;
      plan.spillEnd[0] = 0;
      return;
    }
    const room = spillRegions(scan.runStart, scan.eastEnd, scan.northEnd, scan.runs, plan.laneStart, lanes, plan.spillStart);
    if (plan.spillTarget.length < room) plan.spillTarget = this.int32(room + (room >> 2));
    if (this.records.length < RECORD * (n + room)) this.records = this.float64(RECORD * (n + room + (room >> 2)));
    this.planLanes();
  }

  /** Every lane's partner offsets and spill records (planLaneSpill; ThreadedConvoySwarm plans the lanes on its threads). */
  protected planLanes(): void {
    planSpill(this.list.partner, this.slotStart, this.n, this.lanes, this.plan, this.offsets, this.mark, this.spillOf);
  }

  /** Chunks of a build's scan (ThreadedConvoySwarm: one per lane, so that its threads share a build). */
  protected buildChunks(): number {
    return 1;
  }

  /** The chunks of a build's scan (here in order; ThreadedConvoySwarm spreads them over threads). */
  protected scanList(scan: ScanBuffers, chunks: number): void {
    for (let c = 0; c < chunks; c++) scanChunk(scan, c);
  }

  /** Every lane's gather (here in lane order; ThreadedConvoySwarm spreads the lanes over threads). */
  protected gatherLanes(): void {
    for (let l = 0; l < this.lanes; l++) this.gatherLane(l);
  }

  /** Lane l: its slot and spill records from the agents, and its displacement box. */
  protected gatherLane(l: number): void {
    const { pos, vel, order, records, plan, n } = this;
    gatherChecked(pos, vel, this.buildPos, order, plan.laneStart[l], plan.laneStart[l + 1], records, this.boxes, DISPLACEMENT_BOX * l);
    gatherSpill(pos, vel, order, plan.spillTarget, plan.spillStart[l], plan.spillEnd[l], n, records);
  }

  /** Lane l: the pair terms of its slots (into its slot and spill records). */
  protected sweepLane(l: number): void {
    const { laneStart } = this.plan;
    sweepList(this.records, this.k, this.offsets, this.slotStart, laneStart[l], laneStart[l + 1]);
  }

  /**
   * Every lane's sweep, then every lane's finish. Lane l can be finished once lanes 0 .. l have
   * swept (only they credit its slots): ThreadedConvoySwarm finishes early lanes while late ones
   * still sweep.
   */
  protected sweepAndFinishLanes(dt: number): void {
    for (let l = 0; l < this.lanes; l++) this.sweepLane(l);
    for (let l = 0; l < this.lanes; l++) this.finishLane(l, dt);
  }

  /** Lane l: the spill records of earlier lanes into its slots, then finishAndIntegrate. */
  protected finishLane(l: number, dt: number): void {
    const { laneStart } = this.plan;
    const s0 = laneStart[l];
    const s1 = laneStart[l + 1];
    if (l > 0) reduceSpillInto(this.records, this.plan, l, this.n, s0, s1);
    finishAndIntegrate(this.records, this.order, s0, s1, this.fk, this.lref, dt, this.pos, this.vel, this.acc);
  }

  /** Accelerations and the step from the slot records (the leader's state as it was before the step). */
  private finishList(dt: number): void {
    const { pos, vel, lref, rv, fk } = this;
    fk.maxAccel = this.options.maxAccel;
    fk.maxSpeed = this.options.maxSpeed;
    for (let d = 0; d < 3; d++) {
      lref[d] = pos[d];
      lref[3 + d] = vel[d];
      lref[6 + d] = rv[d];
    }
    this.sweepAndFinishLanes(dt);
  }

  /** Links of the graph: consensus, spacing and n_i from each link alone (repulsion stays from the sweep). */
  private graphSums(): void {
    const { n, pos, vel, sums, k } = this;
    const zeta = this.zeta!;
    fillZeta(this.options.params.graph, this.names!, n, 0, this.names!, '0', pos, zeta);
    for (let i = 0; i < n; i++) {
      const o = SUM_STRIDE * i;
      sums.fill(0, o, o + 5);
      sums[o + 8] = 0;
      for (let j = 0; j < n; j++) if (zeta[i * n + j] === 1) addLink(pos, vel, k, i, j, sums, o);
    }
  }

  /** Accelerations from the sums. Leader: route velocity. Followers: the leader's state. */
  private finish(): void {
    const { n, pos, vel, acc, ref, sums, gains } = this;
    const params = this.options.params;
    ref[3] = this.rv[0];
    ref[4] = this.rv[1];
    ref[5] = this.rv[2];
    finishAcceleration(0, pos, vel, sums, params, gains, ConvoyRole.Leader, ref, this.cohesion, acc, 0);
    ref[0] = pos[0];
    ref[1] = pos[1];
    ref[2] = pos[2];
    ref[3] = vel[0];
    ref[4] = vel[1];
    ref[5] = vel[2];
    for (let i = 1; i < n; i++) finishAcceleration(i, pos, vel, sums, params, gains, ConvoyRole.Follower, ref, this.cohesion, acc, 3 * i);
  }

  /**
   * Accelerations through the links: each receiver's view of the others (comms.ts), then its own
   * pair terms on that view. As AgentHost: a follower that has nothing from the leader flies blind.
   */
  private throughLinks(dt: number, k: PairConstants): void {
    const { n, pos, vel, acc, ref, sums, gains, ids, vPos, vVel, vSeen } = this;
    const params = this.options.params;
    if (!this.links) {
      this.links = new ConvoyLinks(this.comms!, this.options.convoyId ?? 'swarm', dt, Math.round((this.options.staleAfter ?? 5) / dt));
      this.linksDt = dt;
    } else if (dt !== this.linksDt) {
      throw new Error(`ConvoySwarm.step: dt must stay ${this.linksDt} s with a communication model (its delays are in steps), got ${dt}`);
    }
    const links = this.links;
    const model: ResolvedComms = links.modelFor(this.options.type ?? 'vtol')!;
    const zeta = this.zeta && this.names && fillZeta(params.graph, this.names, n, 0, this.names, '0', pos, this.zeta) ? this.zeta : null;
    for (let i = 0; i < n; i++) {
      const o = SUM_STRIDE * i;
      sums.fill(0, o, o + SUM_STRIDE);
      let role: ConvoyRole = ConvoyRole.Leader;
      const count = links.view(this.tick, i, ids, n, pos, vel, model, vPos, vVel, vSeen);
      if (i === 0) {
        for (let d = 0; d < 3; d++) ref[3 + d] = this.rv[d];
      } else {
        role = ConvoyRole.FollowerBlind;
        for (let c = 0; c < count; c++) {
          if (vSeen[c] !== 0) continue;
          role = ConvoyRole.Follower;
          for (let d = 0; d < 3; d++) {
            ref[d] = vPos[d];
            ref[3 + d] = vVel[d];
          }
        }
      }
      for (let c = 0; c < count; c++) {
        const j = vSeen[c];
        addOneSided(vPos, vVel, k, i, j, sums, o, zeta === null || zeta[i * n + j] === 1);
      }
      finishAcceleration(i, vPos, vVel, sums, params, gains, role, ref, this.cohesion, acc, 3 * i);
    }
    this.tick++;
  }

  /** Bounds the accelerations and moves every agent dt on. */
  private integrate(dt: number): void {
    const { n, pos, vel, acc } = this;
    const { maxAccel, maxSpeed } = this.options;
    for (let i = 0; i < n; i++) {
      const o = 3 * i;
      let ax = acc[o];
      let ay = acc[o + 1];
      let az = acc[o + 2];
      const a = Math.sqrt(ax * ax + ay * ay + az * az);
      if (a > maxAccel) {
        const s = maxAccel / a;
        ax *= s;
        ay *= s;
        az *= s;
      }
      let vx = vel[o] + ax * dt;
      let vy = vel[o + 1] + ay * dt;
      let vz = vel[o + 2] + az * dt;
      const v = Math.sqrt(vx * vx + vy * vy + vz * vz);
      if (v > maxSpeed) {
        const s = maxSpeed / v;
        vx *= s;
        vy *= s;
        vz *= s;
      }
      vel[o] = vx;
      vel[o + 1] = vy;
      vel[o + 2] = vz;
      pos[o] += vx * dt;
      pos[o + 1] += vy * dt;
      pos[o + 2] += vz * dt;
    }
  }
}
