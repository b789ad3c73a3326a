import type { CommsLoss, CommsModel, ConvoyComms, VehicleType } from '@cam/protocol';
import { Rng } from './rng';

// The communication model between convoy members (the paper's Remark 1): every directed link j -> i
// carries j's state to i, and may delay it (base + uniform jitter), lose it (independently, or in
// Gilbert-Elliott bursts), not carry it at all beyond `range`, carry at most `rate` states per second,
// and add Gaussian noise to what it carries. Agent i then uses the newest state it has received from
// j, as it was when sent (or, with `predict`, extrapolated by its age): the age of that information
// is what the model studies.
//
// Deterministic: each link has its own random source, seeded from the convoy's seed and the two ids,
// and draws the same numbers per state sent whatever happens to the state; so a link's trace depends
// on nothing but its seed, on every host, in any iteration order. The zero model (no field set, or
// all zero) is not simulated at all: callers keep their exact path.

/** A link model in ticks, resolved for one receiving vehicle type. */
export interface ResolvedComms {
  delay: number;
  jitter: number;
  loss: CommsLoss | null;
  range: number;
  /** Ticks between two states sent (1: every step). */
  every: number;
  noisePosition: number;
  noiseVelocity: number;
  /** Extrapolate a received state by its age (position + velocity x age). */
  predict: boolean;
}

/** Whether a model changes nothing (then no link is simulated). */
export function isZeroComms(m: CommsModel | undefined): boolean {
  if (!m) return true;
  const lossless = !m.loss || (m.loss.kind === 'independent' ? m.loss.p === 0 : m.loss.p === 0 && (m.loss.lossGood ?? 0) === 0);
  return !m.delay && !m.jitter && lossless && m.range === undefined && m.rate === undefined && !m.noise?.position && !m.noise?.velocity;
}

/** Whether a convoy's model is perfect for every receiving type. */
export function isZeroModelEverywhere(comms: ConvoyComms): boolean {
  const { seed: _seed, byType, ...base } = comms;
  return isZeroComms(base) && [byType?.vtol, byType?.quadrotor].every((t) => t === undefined || isZeroComms({ ...base, ...t }));
}

/** The model of the links into an agent of `type`: the convoy-wide fields, replaced by the type's. Null: perfect links. */
export function resolveComms(comms: ConvoyComms | undefined, type: VehicleType, dt: number): ResolvedComms | null {
  if (!comms) return null;
  const { seed: _seed, byType, ...base } = comms;
  const m: CommsModel = { ...base, ...byType?.[type] };
  if (isZeroComms(m)) return null;
  return {
    delay: m.delay ?? 0,
    jitter: m.jitter ?? 0,
    loss: m.loss && !(m.loss.kind === 'independent' && m.loss.p === 0) ? m.loss : null,
    range: m.range ?? Infinity,
    every: m.rate === undefined ? 1 : Math.max(1, Math.round(1 / (m.rate * dt))),
    noisePosition: m.noise?.position ?? 0,
    noiseVelocity: m.noise?.velocity ?? 0,
    predict: m.predict ?? false,
  };
}

/** Gilbert-Elliott loss: a good and a bad state, p = P(good -> bad), r = P(bad -> good) per state sent. */
export class GilbertElliott {
  bad = false;
  constructor(readonly p: number, readonly r: number, readonly lossGood = 0, readonly lossBad = 1) {}

  /** Moves the chain one state on and tells whether that state is lost. Two draws, always. */
  lost(rng: Rng): boolean {
    const move = rng.next();
    this.bad = this.bad ? move >= this.r : move < this.p;
    return rng.next() < (this.bad ? this.lossBad : this.lossGood);
  }
}

/** 32-bit FNV-1a of a string: a link's seed from the convoy seed and the two ids. */
export function linkSeed(seed: number, convoyId: string, from: string, to: string): number {
  let h = 0x811c9dc5 ^ (seed >>> 0);
  const s = `${convoyId}\u0000${from}\u0000${to}`;
  for (let k = 0; k < s.length; k++) {
    h ^= s.charCodeAt(k);
    h = Math.imul(h, 0x01000193);
  }
  return h >>> 0;
}

interface Packet {
  sent: number;
  due: number;
  /** x, y, z, vx, vy, vz as received (noise included). */
  state: Float64Array;
}

/** One directed link j -> i. */
export class Link {
  private readonly rng: Rng;
  private readonly ge: GilbertElliott | null;
  private readonly queue: Packet[] = [];
  private lastSent = -Infinity;
  latest: Packet | null = null;
  sent = 0;
  delivered = 0;

  constructor(readonly model: ResolvedComms, seed: number) {
    this.rng = new Rng(seed);
    const loss = model.loss;
    this.ge = loss?.kind === 'gilbert-elliott' ? new GilbertElliott(loss.p, loss.r, loss.lossGood ?? 0, loss.lossBad ?? 1) : null;
  }

  /**
   * Tick `tick`: sends j's state (`src[o..o+5]` = position, velocity) when the rate allows, `distance`
   * metres from i, then delivers what is due. `dt` turns the delays into ticks.
   */
  step(tick: number, dt: number, src: ArrayLike<number>, o: number, distance: number): void {
    const m = this.model;
    if (tick - this.lastSent >= m.every) {
      this.lastSent = tick;
      this.sent++;
      const rng = this.rng;
      let lost = false;
      if (this.ge) lost = this.ge.lost(rng);
      else if (m.loss?.kind === 'independent') lost = rng.next() < m.loss.p;
      const wait = m.delay + (m.jitter > 0 ? m.jitter * rng.next() : 0);
      const state = new Float64Array(6);
      for (let d = 0; d < 6; d++) state[d] = src[o + d];
      if (m.noisePosition > 0) for (let d = 0; d < 3; d++) state[d] += m.noisePosition * rng.normal();
      if (m.noiseVelocity > 0) for (let d = 3; d < 6; d++) state[d] += m.noiseVelocity * rng.normal();
      if (!lost && distance <= m.range) {
        const packet = { sent: tick, due: tick + Math.round(wait / dt), state };
        // keep the queue ordered by due tick (jitter may reorder states)
        let k = this.queue.length;
        while (k > 0 && this.queue[k - 1].due > packet.due) k--;
        this.queue.splice(k, 0, packet);
      }
    }
    while (this.queue.length > 0 && this.queue[0].due <= tick) {
      const p = this.queue.shift()!;
      this.delivered++;
      if (!this.latest || p.sent > this.latest.sent) this.latest = p;
    }
  }
}

/** What the links of one convoy did on one host. */
export interface LinkStats {
  /** States sent over all links, and how many arrived. */
  sent: number;
  delivered: number;
  /** Neighbour states used by the model (one per receiver, neighbour and step), and their age, seconds. */
  used: number;
  meanAge: number;
  p95Age: number;
}

/** The links of one convoy on one host, created as members are seen. */
export class ConvoyLinks {
  private readonly links = new Map<string, Map<string, Link>>();
  private readonly models = new Map<VehicleType, ResolvedComms | null>();
  private readonly ages: Float64Array;
  private used = 0;
  private ageSum = 0;

  constructor(readonly comms: ConvoyComms, readonly convoyId: string, readonly dt: number, readonly staleTicks: number) {
    this.ages = new Float64Array(staleTicks + 1);
  }

  /** The links into an agent of this type (null: perfect). */
  modelFor(type: VehicleType): ResolvedComms | null {
    if (!this.models.has(type)) this.models.set(type, resolveComms(this.comms, type, this.dt));
    return this.models.get(type)!;
  }

  private link(to: string, from: string, model: ResolvedComms): Link {
    let row = this.links.get(to);
    if (!row) this.links.set(to, (row = new Map()));
    let link = row.get(from);
    if (!link) row.set(from, (link = new Link(model, linkSeed(this.comms.seed ?? 1, this.convoyId, from, to))));
    return link;
  }

  /**
   * Receiver `ids[i]`'s view at `tick` of the others among `ids[0..n)`, whose true states are in
   * `pos`/`vel`: the newest state received from each (no older than staleTicks) is written to
   * `vPos`/`vVel` and its index to `seen`; returns how many. i's own state is copied as it is.
   */
  view(tick: number, i: number, ids: readonly string[], n: number, pos: Float64Array, vel: Float64Array, model: ResolvedComms, vPos: Float64Array, vVel: Float64Array, seen: Int32Array): number {
    const src = new Float64Array(6);
    let count = 0;
    for (let j = 0; j < n; j++) {
      if (j === i) {
        for (let d = 0; d < 3; d++) {
          vPos[3 * i + d] = pos[3 * i + d];
          vVel[3 * i + d] = vel[3 * i + d];
        }
        continue;
      }
      for (let d = 0; d < 3; d++) {
        src[d] = pos[3 * j + d];
        src[3 + d] = vel[3 * j + d];
      }
      const distance = Math.hypot(pos[3 * j] - pos[3 * i], pos[3 * j + 1] - pos[3 * i + 1], pos[3 * j + 2] - pos[3 * i + 2]);
      const link = this.link(ids[i], ids[j], model);
      link.step(tick, this.dt, src, 0, distance);
      const p = link.latest;
      if (!p || tick - p.sent > this.staleTicks) continue;
      const age = tick - p.sent;
      const ahead = model.predict ? age * this.dt : 0;
      for (let d = 0; d < 3; d++) {
        vPos[3 * j + d] = p.state[d] + p.state[3 + d] * ahead;
        vVel[3 * j + d] = p.state[3 + d];
      }
      seen[count++] = j;
      this.ages[age]++;
      this.used++;
      this.ageSum += age;
    }
    return count;
  }

  stats(): LinkStats {
    let sent = 0;
    let delivered = 0;
    for (const row of this.links.values()) {
      for (const link of row.values()) {
        sent += link.sent;
        delivered += link.delivered;
      }
    }
    let p95 = 0;
    if (this.used > 0) {
      const target = 0.95 * this.used;
      let acc = 0;
      for (let a = 0; a < this.ages.length; a++) {
        acc += this.ages[a];
        if (acc >= target) {
          p95 = a;
          break;
        }
      }
    }
    return { sent, delivered, used: this.used, meanAge: this.used > 0 ? (this.ageSum / this.used) * this.dt : 0, p95Age: p95 * this.dt };
  }
}
