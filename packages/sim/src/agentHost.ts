import type {
  AgentSnapshot,
  AgentState,
  Command,
  ConvoyPlan,
  FlightMode,
  Vec3,
  VehicleType,
} from '@cam/protocol';
import { type ConvoyGains, ConvoyRole, DEFAULT_CONVOY_GAINS, SUM_STRIDE, cohesionRadius, convoyAcceleration } from './convoy';
import {
  attitudeControl,
  holdControl,
  landControl,
  takeoffControl,
  velocityControl,
  type WaypointGoal,
  waypointControl,
} from './controllers';
import { type ControlOutput, type Kinematics, newControlOutput, stepVehicle } from './dynamics';
import { type RouteProgress, nearestSegment, routeVelocity } from './route';
import { ConvoyLinks, type LinkStats, isZeroModelEverywhere } from './comms';
import { convoyGraphProblem, fillZeta } from './convoyGraph';
import { SpatialHash } from './spatialHash';
import { SpawnSpecSchema, check, checkCommand, checkPlan } from './validation';
import { type VehicleParams, vehicleParams } from './vehicles';
import { resumeIndex } from './waypointResume';
import { WindField, type WindSpec, stepVehicleInWind } from './wind';

// AgentHost owns a set of agents and steps them on a fixed time step. It has no clock and no
// network: the caller feeds elapsed time (advance), commands, convoy plans and neighbours' states
// (observe), and collects states to publish (takeDue). Everything is deterministic: the same inputs
// in the same order give bit-identical states.
//
// Remote neighbours: owners' clocks are not synchronised, so a received state is extrapolated by
// its age since it was observed here (position + velocity * age, age capped at `maxExtrapolation`);
// states older than `staleAfter` are ignored.

export interface AgentHostOptions {
  /** Time step, s (default 0.02, 50 Hz). */
  dt?: number;
  /** Publication rate per agent, Hz (default 10). */
  publishHz?: number;
  /** Seed of the host's random source (reserved for disturbances; the dynamics use none today). */
  seed?: number;
  /** Tick to start counting from (an adopter may continue a predecessor's clock). Default 0. */
  startTick?: number;
  /** Largest elapsed time one advance() honours, s (default 1): a paused tab does not spin. */
  maxElapsed?: number;
  /** Convoy gains of the l_i terms. */
  convoyGains?: Partial<ConvoyGains>;
  /** Remote states: longest extrapolation (s, default 1) and age after which they are dropped (s, default 5). */
  maxExtrapolation?: number;
  staleAfter?: number;
  /** Wind: vehicles fly relative to the air (see wind.ts). Default none, still air. */
  wind?: WindSpec;
}

export interface SpawnSpec {
  id: string;
  type: VehicleType;
  position: Vec3;
  velocity?: Vec3;
  yaw?: number;
  /** Default 'landed' if position[2] <= 0.5, else 'hold'. */
  mode?: FlightMode;
}

interface Agent {
  id: string;
  type: VehicleType;
  params: Readonly<VehicleParams>;
  k: Kinematics;
  mode: FlightMode;
  /** The active command as the agent flies it (hold carries its position). */
  command: Command | undefined;
  hold: Vec3 | null;
  goal: WaypointGoal | null;
  progress: { index: number };
  route: RouteProgress;
  routeKey: string;
  seq: number;
  epoch: number | undefined;
  lastPublishTick: number;
  dueNow: boolean;
  out: ControlOutput;
  /** Convoy acceleration computed for tick `convoyTick`. */
  convoyAccel: Vec3;
  convoyTick: number;
}

interface Observed {
  state: AgentState;
  receivedTick: number;
}

const copy3 = (v: readonly number[]): Vec3 => [v[0], v[1], v[2]];

export class AgentHost {
  readonly dt: number;
  readonly publishHz: number;
  readonly seed: number;
  private tickCount: number;
  private accTicks = 0;
  private readonly maxElapsed: number;
  private readonly publishEvery: number;
  /** Agents created so far: the next one's publication phase is this modulo publishEvery. */
  private created = 0;
  private readonly gains: ConvoyGains;
  private readonly maxExtrapolationTicks: number;
  private readonly staleTicks: number;
  private readonly agents = new Map<string, Agent>();
  private readonly observed = new Map<string, Observed>();
  private readonly plans = new Map<string, ConvoyPlan>();
  // Convoy scratch space, grown as needed and reused every tick.
  private cPos = new Float64Array(0);
  private cVel = new Float64Array(0);
  private cAcc = new Float64Array(0);
  private cCand = new Int32Array(0);
  private cSums = new Float64Array(0);
  private readonly ref = new Float64Array(6);
  private readonly routeVel = new Float64Array(3);
  private hash: SpatialHash | null = null;
  private cZeta = new Uint8Array(0);
  // Communication model: the links of each convoy with a non-zero model, and a receiver's view.
  private readonly links = new Map<string, ConvoyLinks>();
  private vPos = new Float64Array(0);
  private vVel = new Float64Array(0);
  private vSeen = new Int32Array(0);
  private readonly wind: WindField | null;
  private readonly windNow = new Float64Array(3);

  constructor(options: AgentHostOptions = {}) {
    const dt = options.dt ?? 0.02;
    const publishHz = options.publishHz ?? 10;
    if (!(dt > 0 && dt <= 1)) throw new Error(`AgentHost: dt must be in (0, 1] seconds, got ${dt}`);
    if (!(publishHz > 0 && Number.isFinite(publishHz))) throw new Error(`AgentHost: publishHz must be positive, got ${publishHz}`);
    const startTick = options.startTick ?? 0;
    if (!Number.isInteger(startTick) || startTick < 0) throw new Error(`AgentHost: startTick must be a non-negative integer, got ${startTick}`);
    this.dt = dt;
    this.publishHz = publishHz;
    this.seed = options.seed ?? 1;
    this.tickCount = startTick;
    this.maxElapsed = options.maxElapsed ?? 1;
    this.publishEvery = Math.max(1, Math.round(1 / (publishHz * dt)));
    this.gains = { ...DEFAULT_CONVOY_GAINS, ...options.convoyGains };
    this.maxExtrapolationTicks = Math.round((options.maxExtrapolation ?? 1) / dt);
    this.staleTicks = Math.round((options.staleAfter ?? 5) / dt);
    this.wind = options.wind ? new WindField(options.wind) : null;
  }

  get tick(): number {
    return this.tickCount;
  }

  /** Simulation time, s: tick * dt. */
  get time(): number {
    return this.tickCount * this.dt;
  }

  // ---- agents -------------------------------------------------------------------------------

  spawn(spec: SpawnSpec): AgentState {
    const s = check('spawn', SpawnSpecSchema, spec);
    if (this.agents.has(s.id)) throw new Error(`spawn: id '${s.id}' is already owned here`);
    const mode: FlightMode = s.mode ?? (s.position[2] <= 0.5 ? 'landed' : 'hold');
    const agent = this.create(s.id, s.type, {
      position: copy3(s.position),
      velocity: s.velocity ? copy3(s.velocity) : [0, 0, 0],
      attitude: [0, 0, s.yaw ?? 0],
    });
    this.enterMode(agent, mode);
    // The initial state goes out with the announcement; the next publication comes on the agent's
    // phase (create), at most one interval later.
    agent.dueNow = false;
    return this.stateOf(agent);
  }

  /** Takes over an agent from a snapshot: same state, same active command, no jump. */
  adopt(snapshot: AgentSnapshot): void {
    const { announcement, state } = snapshot;
    if (!announcement || !state) throw new Error('adopt: snapshot needs announcement and state');
    const id = announcement.id;
    if (state.id !== id) throw new Error(`adopt: state.id '${state.id}' differs from announcement.id '${id}'`);
    if (this.agents.has(id)) throw new Error(`adopt: id '${id}' is already owned here`);
    check('adopt', SpawnSpecSchema, { id, type: announcement.type, position: state.position, velocity: state.velocity, yaw: state.attitude?.[2], mode: state.mode });
    const command = snapshot.command ? checkCommand(id, snapshot.command) : undefined;
    const agent = this.create(id, announcement.type, {
      position: copy3(state.position),
      velocity: copy3(state.velocity),
      attitude: copy3(state.attitude),
    });
    agent.seq = state.seq;
    agent.epoch = announcement.epoch ?? state.epoch;
    agent.dueNow = true;
    this.observed.delete(id);
    const finished =
      (state.mode === 'hold' && (command?.kind === 'waypoints' || command?.kind === 'takeoff')) ||
      (state.mode === 'landed' && command?.kind === 'land');
    if (command && !finished) {
      this.apply(agent, command);
      if (command.kind === 'waypoints' && !command.loop) agent.progress.index = resumeIndex(command.waypoints, state.position);
    } else {
      this.enterMode(agent, state.mode === 'landed' ? 'landed' : 'hold');
    }
  }

  remove(id: string): boolean {
    return this.agents.delete(id);
  }

  has(id: string): boolean {
    return this.agents.has(id);
  }

  ids(): string[] {
    return [...this.agents.keys()];
  }

  /** Sets the ownership epoch published with the agent's states. */
  setEpoch(id: string, epoch: number): void {
    this.require('setEpoch', id).epoch = epoch;
  }

  command(id: string, command: Command): void {
    const agent = this.require('command', id);
    this.apply(agent, checkCommand(id, command));
  }

  /** A convoy plan (new or replanned). A 'disbanded' plan clears the convoy (see clearConvoy). */
  setConvoy(plan: ConvoyPlan): void {
    const p = checkPlan(plan);
    if (!p.members.includes(p.leaderId)) throw new Error(`setConvoy: leaderId '${p.leaderId}' is not in members`);
    const graphProblem = convoyGraphProblem(p.params.graph, p.members, p.leaderId);
    if (graphProblem) throw new Error(`setConvoy: ${graphProblem}`);
    if (p.status === 'disbanded') {
      this.clearConvoy(p.id);
      return;
    }
    this.plans.set(p.id, p);
    // Links keep their state (queues, burst state, counters) across replans with the same model.
    const known = this.links.get(p.id);
    if (!p.comms || isZeroModelEverywhere(p.comms)) this.links.delete(p.id);
    else if (!known || JSON.stringify(known.comms) !== JSON.stringify(p.comms)) this.links.set(p.id, new ConvoyLinks(p.comms, p.id, this.dt, this.staleTicks));
  }

  /** What the links of a convoy did here (undefined: perfect links, nothing simulated). */
  linkStats(convoyId: string): LinkStats | undefined {
    return this.links.get(convoyId)?.stats();
  }

  /** Removes a convoy plan; the members owned here that flew it hold where they are. */
  clearConvoy(convoyId: string): void {
    this.plans.delete(convoyId);
    this.links.delete(convoyId);
    for (const agent of this.agents.values()) {
      if (fliesConvoy(agent, convoyId)) {
        this.apply(agent, { kind: 'hold' });
      }
    }
  }

  /** States of agents owned elsewhere, as received. Returns how many were taken (invalid ones are skipped). */
  observe(states: readonly AgentState[]): number {
    let taken = 0;
    for (const s of states) {
      if (!s || typeof s.id !== 'string' || this.agents.has(s.id)) continue;
      if (!isVec(s.position) || !isVec(s.velocity)) continue;
      this.observed.set(s.id, { state: s, receivedTick: this.tickCount });
      taken++;
    }
    return taken;
  }

  /** Forgets a remote agent (removed from the world). */
  forget(id: string): void {
    this.observed.delete(id);
  }

  // ---- time ---------------------------------------------------------------------------------

  advance(elapsedSeconds: number): number {
    if (!Number.isFinite(elapsedSeconds) || elapsedSeconds < 0) {
      throw new Error(`advance: elapsedSeconds must be a finite number >= 0, got ${elapsedSeconds}`);
    }
    this.accTicks += Math.min(elapsedSeconds, this.maxElapsed) / this.dt;
    const n = Math.floor(this.accTicks + 1e-9);
    this.accTicks = Math.max(0, this.accTicks - n);
    for (let i = 0; i < n; i++) this.step();
    return n;
  }

  step(): void {
    // Controls are computed from the states at the start of the tick, then everyone moves: the
    // result does not depend on iteration order.
    this.computeConvoys();
    for (const agent of this.agents.values()) this.control(agent);
    for (const agent of this.agents.values()) {
      if (agent.mode === 'landed') continue;
      if (this.wind) stepVehicleInWind(agent.params, agent.k, agent.out, this.dt, this.wind.at(agent.k.position, this.time, this.windNow));
      else stepVehicle(agent.params, agent.k, agent.out, this.dt);
      this.afterStep(agent);
    }
    this.tickCount++;
    for (const [id, o] of this.observed) if (this.tickCount - o.receivedTick > this.staleTicks) this.observed.delete(id);
  }

  // ---- output -------------------------------------------------------------------------------

  states(): AgentState[] {
    const out: AgentState[] = [];
    for (const agent of this.agents.values()) out.push(this.stateOf(agent));
    return out;
  }

  state(id: string): AgentState | undefined {
    const agent = this.agents.get(id);
    return agent ? this.stateOf(agent) : undefined;
  }

  /**
   * The convoy acceleration the agent was commanded in the last step (before vehicle limits), from
   * the states at the start of that step; undefined when it flew no convoy then.
   */
  convoyCommand(id: string): Vec3 | undefined {
    const agent = this.agents.get(id);
    if (!agent || agent.convoyTick !== this.tickCount - 1) return undefined;
    return copy3(agent.convoyAccel);
  }

  /** The agent's type (what an announcement needs). */
  typeOf(id: string): VehicleType | undefined {
    return this.agents.get(id)?.type;
  }

  snapshot(id: string): { state: AgentState; command?: Command } | undefined {
    const agent = this.agents.get(id);
    if (!agent) return undefined;
    const state = this.stateOf(agent);
    const command = this.resumableCommand(agent);
    return command ? { state, command } : { state };
  }

  /**
   * States due for publication: each agent at publishHz on its own phase (agents created one after
   * the other take the ticks of an interval in turn), and at once after adoption, a command or a
   * mode change.
   */
  takeDue(): AgentState[] {
    const out: AgentState[] = [];
    for (const agent of this.agents.values()) {
      if (!agent.dueNow && this.tickCount - agent.lastPublishTick < this.publishEvery) continue;
      agent.seq++;
      // A publication out of turn (a command, a mode change) keeps the agent's phase.
      if (this.tickCount - agent.lastPublishTick >= this.publishEvery) agent.lastPublishTick = this.tickCount;
      agent.dueNow = false;
      out.push(this.stateOf(agent));
    }
    return out;
  }

  // ---- internals ----------------------------------------------------------------------------

  private require(what: string, id: string): Agent {
    const agent = this.agents.get(id);
    if (!agent) throw new Error(`${what}: unknown agent '${id}' (not owned here)`);
    return agent;
  }

  private create(id: string, type: VehicleType, k: Kinematics): Agent {
    const agent: Agent = {
      id,
      type,
      params: vehicleParams(type),
      k,
      mode: 'hold',
      command: undefined,
      hold: null,
      goal: null,
      progress: { index: 0 },
      route: { segment: -1 },
      routeKey: '',
      seq: 0,
      epoch: undefined,
      // Phases spread round robin over the ticks of an interval: a host that spawns or adopts many
      // agents at once publishes a share of them every tick, not all of them on one.
      lastPublishTick: this.tickCount - (this.created++ % this.publishEvery),
      dueNow: false,
      out: newControlOutput(),
      convoyAccel: [0, 0, 0],
      convoyTick: -1,
    };
    this.agents.set(id, agent);
    return agent;
  }

  private stateOf(agent: Agent): AgentState {
    const state: AgentState = {
      id: agent.id,
      seq: agent.seq,
      t: this.time,
      position: copy3(agent.k.position),
      velocity: copy3(agent.k.velocity),
      attitude: copy3(agent.k.attitude),
      mode: agent.mode,
    };
    if (agent.epoch !== undefined) state.epoch = agent.epoch;
    return state;
  }

  private setMode(agent: Agent, mode: FlightMode): void {
    if (agent.mode !== mode) agent.dueNow = true;
    agent.mode = mode;
  }

  /** Enters a mode without a command of its own (spawn, adoption): landed, land, or else hold in place. */
  private enterMode(agent: Agent, mode: FlightMode): void {
    if (mode === 'landed') {
      agent.command = undefined;
      agent.hold = null;
      agent.goal = null;
      this.land(agent);
      this.setMode(agent, 'landed');
    } else if (mode === 'land') {
      this.apply(agent, { kind: 'land' });
    } else {
      this.apply(agent, { kind: 'hold' });
    }
  }

  private land(agent: Agent): void {
    const k = agent.k;
    k.velocity[0] = 0;
    k.velocity[1] = 0;
    k.velocity[2] = 0;
    k.attitude[0] = 0;
    k.attitude[1] = 0;
  }

  private apply(agent: Agent, command: Command): void {
    agent.dueNow = true;
    agent.goal = null;
    agent.hold = null;
    switch (command.kind) {
      case 'hold': {
        agent.hold = copy3(command.position ?? agent.k.position);
        agent.command = { kind: 'hold', position: copy3(agent.hold) };
        this.setMode(agent, 'hold');
        return;
      }
      case 'takeoff':
        agent.command = command;
        this.setMode(agent, 'takeoff');
        return;
      case 'land':
        agent.command = command;
        this.setMode(agent, agent.mode === 'landed' ? 'landed' : 'land');
        return;
      case 'waypoints':
        agent.command = command;
        agent.goal = {
          waypoints: command.waypoints.map(copy3),
          tolerance: command.tolerance ?? agent.params.arrivalTolerance,
          speed: Math.min(command.speed ?? agent.params.cruiseSpeed, agent.params.maxSpeed),
          loop: command.loop ?? false,
        };
        agent.progress.index = 0;
        this.setMode(agent, 'waypoint');
        return;
      case 'velocity':
        agent.command = command;
        this.setMode(agent, 'velocity');
        return;
      case 'attitude':
        agent.command = command;
        this.setMode(agent, 'attitude');
        return;
      case 'convoy':
        agent.command = command;
        agent.hold = copy3(agent.k.position); // where to wait while the plan is unknown
        agent.routeKey = '';
        this.setMode(agent, 'convoy');
        return;
    }
  }

  /** The active command in a form a new owner resumes from exactly where this one is. */
  private resumableCommand(agent: Agent): Command | undefined {
    const c = agent.command;
    if (!c || c.kind !== 'waypoints' || !agent.goal) return c;
    const wps = agent.goal.waypoints;
    const i = agent.progress.index;
    const rest: Vec3[] = agent.goal.loop
      ? [...wps.slice(i), ...wps.slice(0, i)]
      : // Lead with the current position so the resumed leg starts where the agent is.
        [copy3(agent.k.position), ...wps.slice(i)];
    return { ...c, waypoints: rest };
  }

  private control(agent: Agent): void {
    const p = agent.params;
    const k = agent.k;
    const out = agent.out;
    const c = agent.command;
    switch (agent.mode) {
      case 'landed':
        return;
      case 'hold':
        holdControl(p, k, agent.hold ?? k.position, out);
        return;
      case 'takeoff':
        if (c?.kind === 'takeoff' && takeoffControl(p, k, c.altitude, out)) {
          // Arrived: hold here from the next tick; this tick still flies the take-off output.
          agent.hold = [k.position[0], k.position[1], c.altitude];
          agent.command = { kind: 'hold', position: copy3(agent.hold) };
          this.setMode(agent, 'hold');
        }
        return;
      case 'land':
        landControl(p, k, out);
        return;
      case 'waypoint':
        if (agent.goal && waypointControl(p, k, agent.goal, agent.progress, out)) {
          const last = agent.goal.waypoints[agent.goal.waypoints.length - 1];
          agent.goal = null;
          agent.hold = copy3(last);
          agent.command = { kind: 'hold', position: copy3(last) };
          this.setMode(agent, 'hold');
        }
        return;
      case 'velocity':
        if (c?.kind === 'velocity') velocityControl(p, k, c.velocity[0], c.velocity[1], c.velocity[2], out);
        return;
      case 'attitude':
        if (c?.kind === 'attitude') attitudeControl(p, k, c.attitude, c.climbRate ?? 0, out);
        return;
      case 'convoy': {
        if (agent.convoyTick !== this.tickCount) {
          holdControl(p, k, agent.hold ?? k.position, out);
          return;
        }
        const a = agent.convoyAccel;
        out.accel[0] = a[0];
        out.accel[1] = a[1];
        out.accel[2] = a[2];
        out.tilt = null;
        const v = k.velocity;
        out.yaw = Math.hypot(v[0], v[1]) > 1 ? Math.atan2(v[1], v[0]) : NaN;
        return;
      }
    }
  }

  private afterStep(agent: Agent): void {
    if (agent.mode === 'land' && agent.k.position[2] <= 0) {
      agent.k.position[2] = 0;
      this.land(agent);
      agent.command = undefined;
      this.setMode(agent, 'landed');
    }
  }

  /** Known state of a convoy member at the start of this tick: owned (exact) or remote (extrapolated). */
  private known(id: string, pos: Float64Array, vel: Float64Array, at: number): boolean {
    const own = this.agents.get(id);
    if (own) {
      const k = own.k;
      pos[at] = k.position[0];
      pos[at + 1] = k.position[1];
      pos[at + 2] = k.position[2];
      vel[at] = k.velocity[0];
      vel[at + 1] = k.velocity[1];
      vel[at + 2] = k.velocity[2];
      return true;
    }
    const o = this.observed.get(id);
    if (!o) return false;
    const age = Math.min(this.tickCount - o.receivedTick, this.maxExtrapolationTicks) * this.dt;
    const s = o.state;
    for (let d = 0; d < 3; d++) {
      pos[at + d] = s.position[d] + s.velocity[d] * age;
      vel[at + d] = s.velocity[d];
    }
    return true;
  }

  private computeConvoys(): void {
    for (const plan of this.plans.values()) {
      if (plan.members.some((id) => fliesConvoy(this.agents.get(id), plan.id))) this.computeConvoy(plan);
    }
  }

  private computeConvoy(plan: ConvoyPlan): void {
    const m = plan.members.length;
    if (this.cPos.length < 3 * m) {
      this.cPos = new Float64Array(3 * m);
      this.cVel = new Float64Array(3 * m);
      this.cAcc = new Float64Array(3 * m);
      this.cCand = new Int32Array(m);
      this.cSums = new Float64Array(SUM_STRIDE * m);
    }
    const pos = this.cPos;
    const vel = this.cVel;
    const ids: string[] = [];
    for (const id of plan.members) if (this.known(id, pos, vel, 3 * ids.length)) ids.push(id);
    const n = ids.length;
    const leaderIdx = ids.indexOf(plan.leaderId);
    const ref = this.ref;
    const params = plan.params;
    const cohesion = cohesionRadius(params, m);
    if (this.cZeta.length < n * n) this.cZeta = new Uint8Array(m * m);
    const links = this.links.get(plan.id) ?? null;
    if (links && this.vPos.length < 3 * m) {
      this.vPos = new Float64Array(3 * m);
      this.vVel = new Float64Array(3 * m);
      this.vSeen = new Int32Array(m);
    }
    const zeta = fillZeta(params.graph, ids, n, leaderIdx, plan.members, plan.leaderId, pos, this.cZeta) ? this.cZeta : null;
    let hash: SpatialHash | null = null;
    if (n > 32) {
      if (!this.hash || this.hash.cellSize !== params.sigma) this.hash = new SpatialHash(params.sigma);
      hash = this.hash;
      hash.build(pos, n);
    } else {
      for (let j = 0; j < n; j++) this.cCand[j] = j;
    }
    for (let i = 0; i < n; i++) {
      const agent = this.agents.get(ids[i]);
      if (!fliesConvoy(agent, plan.id)) continue;
      let role: ConvoyRole = ConvoyRole.FollowerBlind;
      if (i === leaderIdx) {
        role = ConvoyRole.Leader;
        const key = `${plan.id}#${plan.revision}`;
        if (agent.routeKey !== key) {
          agent.routeKey = key;
          agent.route.segment = nearestSegment(plan.route, agent.k.position);
        }
        const rv = this.routeVel;
        routeVelocity(plan.route, agent.route, agent.k.position, plan.speed, Math.max(100, 4 * plan.speed), 0.5 * agent.params.maxDecel, rv);
        ref[3] = rv[0];
        ref[4] = rv[1];
        ref[5] = rv[2];
      } else if (leaderIdx >= 0) {
        role = ConvoyRole.Follower;
        for (let d = 0; d < 3; d++) {
          ref[d] = pos[3 * leaderIdx + d];
          ref[3 + d] = vel[3 * leaderIdx + d];
        }
      }
      const model = links?.modelFor(agent.type) ?? null;
      if (links && model) {
        // Through the links: i's own state, and what it has received from each of the others.
        const vPos = this.vPos;
        const vVel = this.vVel;
        const count = links.view(this.tickCount, i, ids, n, pos, vel, model, vPos, vVel, this.vSeen);
        if (role === ConvoyRole.Follower) {
          role = ConvoyRole.FollowerBlind;
          for (let c = 0; c < count; c++) {
            if (this.vSeen[c] !== leaderIdx) continue;
            role = ConvoyRole.Follower;
            for (let d = 0; d < 3; d++) {
              ref[d] = vPos[3 * leaderIdx + d];
              ref[3 + d] = vVel[3 * leaderIdx + d];
            }
          }
        }
        convoyAcceleration(i, vPos, vVel, this.vSeen, count, params, this.gains, role, ref, cohesion, this.cSums, this.cAcc, 3 * i, zeta, n);
      } else {
        const count = hash ? hash.query(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], this.cCand) : n;
        convoyAcceleration(i, pos, vel, this.cCand, count, params, this.gains, role, ref, cohesion, this.cSums, this.cAcc, 3 * i, zeta, n);
      }
      agent.convoyAccel[0] = this.cAcc[3 * i];
      agent.convoyAccel[1] = this.cAcc[3 * i + 1];
      agent.convoyAccel[2] = this.cAcc[3 * i + 2];
      agent.convoyTick = this.tickCount;
    }
  }
}

/** Whether the agent is flying convoy `convoyId` (convoy mode under that convoy's command). */
function fliesConvoy(agent: Agent | undefined, convoyId: string): agent is Agent {
  return agent !== undefined && agent.mode === 'convoy' && agent.command?.kind === 'convoy' && agent.command.convoyId === convoyId;
}

function isVec(v: unknown): v is Vec3 {
  return Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number' && Number.isFinite(x));
}
