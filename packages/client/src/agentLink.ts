import type {
  AdoptAgents,
  AgentAnnouncement,
  AgentCommand,
  AgentSnapshot,
  AgentState,
  Command,
  ConvoyPlan,
  OwnerKind,
  OwnershipChanged,
  StatesRefused,
  TopicName,
  WorldSnapshot,
} from '@cam/protocol';
import type { CamClient } from './client';
import type { StateFrame } from './frames';
import { NO_EPOCH } from '@cam/protocol';
import type { CamStatus } from './options';

// AgentLink binds a host of agents (the simulation's AgentHost, or a proxy of one in another thread)
// to a CamClient: it announces the agents spawned there, publishes their due states, applies the
// commands addressed to them and the convoy plans, adopts agents the hub hands over (AdoptAgents) or
// gives back (an owner reclaiming its agents), lets go of them (ReleaseAgents, removal, another
// owner), feeds everyone else's states in as neighbours, and after a full reconnect announces again
// what the hub no longer lists. The browser tab, the headless worker and the live runner use it.
//
// Why here and through `LinkedHost`: packages depend one way (protocol <- client <- web, services;
// protocol <- sim) and `packages/sim` has no network code, so the link cannot import the AgentHost
// and the host cannot know the link. The link sits beside the client it drives and names only what
// it needs from a host; AgentHost satisfies it as it is, and the tab's SimBridge (the main thread's
// handle on the AgentHost in its Web Worker) satisfies it too, answering adopt and command with
// promises. The epoch of each agent has one source: the link learns it (announce, adoption,
// ownership change, snapshot) and sets it on the host, which stamps it on every state it makes.

/** Topics the link needs; it subscribes to them itself unless told the caller's subscription has them. */
export const LINK_TOPICS: readonly TopicName[] = ['AgentState', 'OwnershipChanged', 'AgentRemoved', 'ConvoyPlan'];

/** What the link needs of a host of agents. Methods may answer with a promise (a host in another thread). */
export interface LinkedHost {
  /** Host clock, s. With it, adopted agents publish their previous owner's clock carried on. */
  readonly time?: number;
  has(id: string): boolean;
  ids(): string[];
  adopt(snapshot: AgentSnapshot): void | Promise<unknown>;
  remove(id: string): unknown;
  /** The ownership epoch the host stamps on the agent's states. */
  setEpoch(id: string, epoch: number): void;
  command(id: string, command: Command): void | Promise<unknown>;
  setConvoy(plan: ConvoyPlan): void;
  /** States of agents owned elsewhere (neighbours). */
  observe(states: readonly AgentState[]): unknown;
  /** A remote agent left the world. */
  forget(id: string): void;
}

/** A host the link may step in real time itself (AgentHost is one). */
export interface SteppedHost extends LinkedHost {
  advance(elapsedSeconds: number): number;
  takeDue(): AgentState[];
}

export interface AgentLinkOptions {
  /** The identity the client said Hello with. */
  ownerId: string;
  ownerKind: OwnerKind;
  /** Subscribe to LINK_TOPICS (batched) on connect; default true. False when the caller's subscription has them. */
  subscribe?: boolean;
  /** Let go of every agent as soon as the connection is not 'connected' (a worker: the hub hands them on at once). */
  dropWhenOffline?: boolean;
  /** Flies an old hand-over snapshot forward by `ageSeconds` before it is adopted (a worker). */
  catchUp?(snapshot: AgentSnapshot, ageSeconds: number): AgentSnapshot;
  /**
   * An owner that comes back for its agents (a tab after a reload or a reconnect): agents the hub
   * says are this owner's and that the host does not fly are adopted, from the world snapshot or,
   * on an OwnershipChanged, from what this returns. Without it, only AdoptAgents brings agents in.
   */
  lastKnown?(id: string): AgentSnapshot | undefined;
  /** A command for an agent flown here was applied (no error) or refused. Without it, refusals go to warn. */
  onCommand?(command: AgentCommand, error?: Error): void;
  /** Problems (refused states, plans, commands, adoptions); the link keeps running. */
  warn?(message: string): void;
  /** What happened (adoptions). */
  log?(message: string): void;
}

interface Own {
  announcement: AgentAnnouncement;
  epoch: number;
  /** Published t = host t + this (an adopted agent's clock goes on from its previous owner's). */
  tOffset: number;
  /** Latest state published: what a re-announcement carries. */
  last: AgentState | undefined;
}

/** Age of a hand-over snapshot's state at `hubNowMs`, s (from the hub's receive time, else `fallbackHubMs`; never negative). */
export function snapshotAge(snapshot: AgentSnapshot, hubNowMs: number, fallbackHubMs: number): number {
  const at = snapshot.receivedAt ?? fallbackHubMs;
  return Math.max(0, (hubNowMs - at) / 1000);
}

const message = (error: unknown): string => (error instanceof Error ? error.message : String(error));

export class AgentLink<H extends LinkedHost = LinkedHost> {
  private client: CamClient | undefined;
  private offs: (() => void)[] = [];
  /** Agents this link flies for the hub, with their epochs. */
  private readonly own = new Map<string, Own>();
  /** Highest epoch seen per agent with its owner, so a late hand-over cannot undo a newer one. */
  private readonly latest = new Map<string, { epoch: number; ownerId: string }>();
  private timer: ReturnType<typeof setInterval> | undefined;
  /** Agents being announced again (a refusal of their states said the hub lacks them). */
  private readonly reannouncing = new Set<string>();
  private readonly warn: (message: string) => void;

  constructor(
    readonly host: H,
    private readonly options: AgentLinkOptions,
  ) {
    this.warn = options.warn ?? ((m) => console.warn(`AgentLink ${options.ownerId}: ${m}`));
  }

  get ownerId(): string {
    return this.options.ownerId;
  }

  /** The client bound now, if any. */
  get current(): CamClient | undefined {
    return this.client;
  }

  /** Ids of the agents flown for the hub (announced or adopted). */
  owned(): string[] {
    return [...this.own.keys()];
  }

  epochOf(id: string): number | undefined {
    return this.own.get(id)?.epoch;
  }

  /**
   * Binds to a client (a previous one is let go). Handlers are in place when this returns, before
   * the promise settles; with `subscribe` it settles once the first snapshot has been applied.
   * Every snapshot (the first and each after a full reconnect) reconciles the agents flown here.
   */
  async connect(client: CamClient): Promise<void> {
    this.disconnect();
    this.client = client;
    this.offs.push(
      client.on('AgentCommand', (c) => void this.command(c)),
      client.on('ConvoyPlan', (plan) => this.setConvoy(plan)),
      client.on('AgentState', (s) => this.observe([s])),
      client.on('AgentStateBatch', (b) => this.observe(b.states)),
      client.onStateFrame((f) => this.observeFrame(f)),
      client.on('AgentRemoved', (r) => this.removed(r.id)),
      client.on('OwnershipChanged', (o) => void this.ownershipChanged(o)),
      client.onSnapshot((snapshot) => this.reconcile(snapshot)),
      client.onStatesRefused((refusal) => this.statesRefused(refusal)),
      client.onStatus((status) => this.statusChanged(status)),
    );
    if (this.options.subscribe !== false) await client.subscribe({ topics: [...LINK_TOPICS], batched: true });
    if (this.client !== client) return;
    // After the first snapshot, so that the epochs it lists are known before any hand-over is taken.
    this.offs.push(client.onAdopt((adoption) => this.adoptAll(adoption)));
  }

  /** Unbinds from the client and stops the loop; the host keeps its agents. */
  disconnect(): void {
    this.stop();
    for (const off of this.offs) off();
    this.offs = [];
    this.client = undefined;
  }

  /** Steps the host in real time every `periodMs` and publishes its due states. */
  run(this: AgentLink<SteppedHost>, periodMs = 20): void {
    if (this.timer) return;
    let last = performance.now();
    this.timer = setInterval(() => {
      const now = performance.now();
      const elapsed = (now - last) / 1000;
      last = now;
      if (this.host.ids().length === 0) return;
      this.host.advance(elapsed);
      const due = this.host.takeDue();
      if (due.length > 0) this.publish(due);
    }, periodMs);
  }

  stop(): void {
    if (this.timer) clearInterval(this.timer);
    this.timer = undefined;
  }

  /**
   * Announces an agent the caller has just spawned in the host; returns its epoch, which the host
   * stamps on its states from now on. A refused announcement takes the agent out of the host.
   */
  async announce(announcement: AgentAnnouncement): Promise<number> {
    const id = announcement.id;
    let epoch: number;
    try {
      ({ epoch } = await this.require().announce(announcement));
    } catch (error) {
      this.host.remove(id);
      throw error;
    }
    this.own.set(id, { announcement: { ...announcement, epoch }, epoch, tOffset: 0, last: undefined });
    this.note(id, epoch, this.ownerId);
    this.host.setEpoch(id, epoch);
    return epoch;
  }

  /**
   * Publishes states the host made: only of agents flown for the hub, only while connected, none
   * stamped with an epoch older than the agent's (the host has not heard of the newer one yet).
   */
  publish(states: readonly AgentState[]): void {
    const client = this.client;
    if (!client || client.status !== 'connected') return;
    const out: AgentState[] = [];
    for (const s of states) {
      const own = this.own.get(s.id);
      if (!own || (s.epoch !== undefined && s.epoch < own.epoch)) continue;
      if (own.tOffset !== 0) s.t = Math.max(0, s.t + own.tOffset);
      own.last = s;
      out.push(s);
    }
    if (out.length === 0) return;
    try {
      client.publishStates(out);
    } catch (error) {
      this.warn(`publish refused: ${message(error)}`);
    }
  }

  /** Takes an agent out of the world (as its owner) and out of the host. */
  async remove(id: string, by?: string): Promise<void> {
    await this.require().removeAgent(by === undefined ? { id, reason: 'removed' } : { id, reason: 'removed', by });
    this.drop(id);
  }

  /** Hands agents to the hub, which gives them to a worker now; the host lets go of them. */
  async release(ids: readonly string[]): Promise<void> {
    await this.require().releaseAgents({ ids: [...ids] });
    for (const id of ids) this.drop(id);
  }

  // ---- from the hub

  private async command(c: AgentCommand): Promise<void> {
    if (!this.host.has(c.agentId)) return;
    try {
      await this.host.command(c.agentId, c.command);
      this.options.onCommand?.(c);
    } catch (error) {
      const err = error instanceof Error ? error : new Error(String(error));
      if (this.options.onCommand) this.options.onCommand(c, err);
      else this.warn(`command for ${c.agentId} refused: ${err.message}`);
    }
  }

  private setConvoy(plan: ConvoyPlan): void {
    try {
      this.host.setConvoy(plan);
    } catch (error) {
      this.warn(`convoy plan ${plan.id} refused: ${message(error)}`);
    }
  }

  private observe(states: readonly AgentState[]): void {
    let others: AgentState[] | undefined;
    for (const s of states) {
      if (this.host.has(s.id)) continue;
      (others ??= []).push(s);
    }
    if (others) this.host.observe(others);
  }

  /** Others' states from a compact frame: the host observes objects (it keeps them), so they are made here. */
  private observeFrame(f: StateFrame): void {
    let others: AgentState[] | undefined;
    for (let i = 0; i < f.count; i++) {
      const id = f.idOf(i);
      if (id === undefined || this.host.has(id)) continue;
      const k = 3 * i;
      const epoch = f.epoch[i];
      (others ??= []).push({
        id,
        seq: f.seq[i],
        t: f.t[i],
        position: [f.position[k], f.position[k + 1], f.position[k + 2]],
        velocity: [f.velocity[k], f.velocity[k + 1], f.velocity[k + 2]],
        attitude: [f.attitude[k], f.attitude[k + 1], f.attitude[k + 2]],
        mode: f.modeOf(i),
        ...(epoch === NO_EPOCH ? {} : { epoch }),
      });
    }
    if (others) this.host.observe(others);
  }

  private removed(id: string): void {
    this.latest.delete(id);
    if (this.own.has(id) || this.host.has(id)) this.drop(id);
    else this.host.forget(id);
  }

  private async ownershipChanged(o: OwnershipChanged): Promise<void> {
    this.note(o.id, o.epoch, o.ownerId);
    const own = this.own.get(o.id);
    if (o.ownerId !== this.ownerId) {
      // Someone else flies it now (a hand-over, a reclaim, an operator).
      if (own && o.epoch > own.epoch) this.drop(o.id);
      return;
    }
    if (own) {
      // Ours on a new connection (reclaimed after a reconnect): states carry the new epoch from now on.
      if (o.epoch > own.epoch) this.setEpoch(o.id, own, o.epoch);
      return;
    }
    let known: AgentSnapshot | undefined;
    try {
      known = this.options.lastKnown?.(o.id);
    } catch (error) {
      this.warn(`cannot adopt ${o.id}: ${message(error)}`);
    }
    if (known) await this.take(known, o.epoch, 0);
  }

  private adoptAll(adoption: AdoptAgents): void {
    const now = this.client?.hubNow() ?? Date.now();
    for (const snapshot of adoption.agents) {
      const id = snapshot.announcement.id;
      const epoch = snapshot.announcement.epoch ?? 0;
      const newer = this.latest.get(id);
      if (newer && newer.epoch > epoch && newer.ownerId !== this.ownerId) continue; // already moved on
      this.note(id, epoch, this.ownerId);
      let flown = snapshot;
      const age = snapshotAge(snapshot, now, adoption.hubTime);
      try {
        if (this.options.catchUp) flown = this.options.catchUp(snapshot, age);
      } catch (error) {
        this.warn(`cannot adopt ${id}: ${message(error)}`);
        continue;
      }
      const time = this.host.time;
      // The agent's clock goes on from its previous owner's, advanced by the real time that passed.
      void this.take(flown, epoch, time === undefined ? 0 : snapshot.state.t + age - time);
    }
    this.options.log?.(`${this.ownerId}: adopted ${adoption.agents.length} agents (${adoption.reason}); flying ${this.host.ids().length}`);
  }

  /** The world as the hub has it (first subscribe, each full reconnect): reconcile the agents flown here. */
  private reconcile(snapshot: WorldSnapshot): void {
    const listed = new Set<string>();
    const others: AgentState[] = [];
    for (const entry of snapshot.agents) {
      const a = entry.announcement;
      listed.add(a.id);
      this.note(a.id, entry.epoch, a.ownerId);
      const own = this.own.get(a.id);
      if (a.ownerId !== this.ownerId) {
        if (own || this.host.has(a.id)) this.drop(a.id); // someone else flies it now
        else others.push(entry.state);
      } else if (own) {
        if (own.epoch !== entry.epoch) this.setEpoch(a.id, own, entry.epoch);
      } else if (this.options.lastKnown && !this.host.has(a.id)) {
        // Ours from before a reload or a reconnect: fly it on from the hub's last state.
        const resumed: AgentSnapshot = { announcement: a, state: entry.state };
        if (entry.command) resumed.command = entry.command;
        void this.take(resumed, entry.epoch, 0);
      }
    }
    if (others.length > 0) this.host.observe(others);
    for (const plan of snapshot.convoys) this.setConvoy(plan);
    // Flown here but gone from the hub (it let go of them while we were away): announce them again.
    for (const [id, own] of this.own) if (!listed.has(id)) void this.reannounce(id, own);
  }

  /**
   * The hub no longer has agents flown here (it restarted without them, or they went while we were
   * away: "no agent ...; announce it first"), or holds them for an older connection of this owner
   * ("announce it again to reclaim it"): announce them again, once per agent at a time.
   */
  private statesRefused(refusal: StatesRefused): void {
    const gone = refusal.reason === 'unknown-agent';
    const elsewhere = refusal.reason === 'not-owner' && refusal.message.includes('another connection of');
    if (!gone && !elsewhere) return;
    for (const id of refusal.agentIds ?? []) {
      const own = this.own.get(id);
      if (!own || this.reannouncing.has(id)) continue;
      this.reannouncing.add(id);
      void this.reannounce(id, own).finally(() => this.reannouncing.delete(id));
    }
  }

  private statusChanged(status: CamStatus): void {
    // Off the hub, a worker owns nothing: the hub has handed its agents on already.
    if (this.options.dropWhenOffline && status !== 'connected') for (const id of [...this.own.keys()]) this.drop(id);
  }

  // ---- internals

  private require(): CamClient {
    const client = this.client;
    if (!client || client.status !== 'connected') throw new Error(`not connected to the hub (${client?.status ?? 'no client'})`);
    return client;
  }

  /** Adopts an agent under `epoch` as this owner's; false when the host refused it. */
  private async take(snapshot: AgentSnapshot, epoch: number, tOffset: number): Promise<boolean> {
    const id = snapshot.announcement.id;
    const announcement: AgentAnnouncement = { ...snapshot.announcement, ownerId: this.ownerId, ownerKind: this.options.ownerKind, epoch };
    if (this.host.has(id)) this.host.remove(id);
    const own: Own = { announcement, epoch, tOffset, last: undefined };
    this.own.set(id, own);
    try {
      await this.host.adopt({ ...snapshot, announcement, state: { ...snapshot.state, epoch } });
      return true;
    } catch (error) {
      if (this.own.get(id) === own) this.own.delete(id);
      this.warn(`cannot adopt ${id}: ${message(error)}`);
      return false;
    }
  }

  private async reannounce(id: string, own: Own): Promise<void> {
    const client = this.client;
    if (!client) return;
    const { epoch: _stale, ...state } = own.last ?? own.announcement.state;
    const { epoch: _old, ...announcement } = own.announcement;
    try {
      const { epoch } = await client.announce({ ...announcement, state });
      if (this.own.get(id) === own) this.setEpoch(id, own, epoch);
    } catch (error) {
      this.warn(`cannot announce ${id} again: ${message(error)}`);
    }
  }

  private setEpoch(id: string, own: Own, epoch: number): void {
    own.epoch = epoch;
    own.announcement = { ...own.announcement, epoch };
    this.note(id, epoch, this.ownerId);
    this.host.setEpoch(id, epoch);
  }

  private note(id: string, epoch: number, ownerId: string): void {
    const known = this.latest.get(id);
    if (!known || epoch >= known.epoch) this.latest.set(id, { epoch, ownerId });
  }

  private drop(id: string): void {
    this.host.remove(id);
    this.own.delete(id);
  }
}
