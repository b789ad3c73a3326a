import { AgentLink, hostWind, type CamClient } from '@cam/client';
import {
  AgentCommand as AgentCommandSchema,
  DEFAULT_WORLD,
  validate,
  type AgentAnnouncement,
  type AgentCommand as AgentCommandMessage,
  type AgentRemoved,
  type AgentSnapshot,
  type AgentState,
  type Command,
  type ConvoyPlan,
  type NoFlyZone,
  type OwnershipChanged,
  type SarOperation,
  type VehicleType,
  type WorldDescription,
  type WorldSnapshot,
} from '@cam/protocol';
import { geodeticToEnu } from '@cam/sim';
import type { Identity } from './identity';
import { HubLink, type LinkStatus } from './net/hubLink';
import { FRAME_STRIDE, MODES } from './sim/messages';
import { SimBridge } from './sim/simBridge';
import { Advisories } from './conflicts/advisories';
import { DrawAges } from './drawAge';
import { AgentStore } from './store';
import { EventLog, WorldState } from './worldEvents';

// The tab's controller: owns the agent store, the simulation worker and the hub link, and keeps
// them consistent. Own agents: spawned in the worker and announced through the AgentLink, which
// binds the worker (SimBridge) to the hub: due states published, commands and convoy plans handed
// to the worker, agents adopted back after a reload or a reconnect, announced again if the hub let
// go of them. Everyone else's agents: kept from announcements, states and snapshots for drawing.

export interface SpawnRequest {
  type: VehicleType;
  /** ENU metres; default: a free spot near the ballpark, in the air. */
  position?: [number, number, number];
  name?: string;
}

const OBSERVE_EVERY_MS = 100;

export class App {
  readonly store: AgentStore;
  /** Compact state frames received, their states, and main-thread ms spent applying them to the store (for __cam.stateFrames()). */
  readonly stateFrames = { frames: 0, states: 0, applyMs: 0 };
  /** Publish-to-draw of remote states, recorded while a profile runs (drawAge.ts). */
  readonly drawAges = new DrawAges();
  readonly bridge = new SimBridge();
  readonly link: HubLink;
  /** Binds the simulation worker's agents to the hub (the client of `link`). */
  readonly simLink: AgentLink<SimBridge>;
  readonly events = new EventLog();
  readonly world = new WorldState();
  /** The conflict service's latest advisory (transient: the hub keeps none). */
  readonly advisories = new Advisories();
  /** Called with each new hub client before it subscribes: modules of their own add their topic handlers. */
  readonly clientListeners = new Set<(client: CamClient) => void>();
  worldDescription: WorldDescription = DEFAULT_WORLD;
  statusDetail = '';
  private lastObserve = 0;
  private readonly statusListeners = new Set<(s: LinkStatus, detail: string) => void>();
  private readonly worldListeners = new Set<() => void>();
  private rand = 1;

  constructor(
    readonly identity: Identity,
    hubUrl: string,
  ) {
    this.store = new AgentStore(identity.ownerId);
    this.simLink = new AgentLink(this.bridge, {
      ownerId: identity.ownerId,
      ownerKind: 'tab',
      subscribe: false, // the hub link's subscription has the topics it needs
      lastKnown: (id) => this.lastKnown(id),
      onCommand: (c, err) => this.commanded(c, err),
      warn: (message) => this.events.add('error', message),
    });
    this.link = new HubLink({
      url: hubUrl,
      ownerId: identity.ownerId,
      name: identity.name,
      attach: (client) => this.attach(client),
      onSnapshot: (s) => this.applySnapshot(s),
      onStatus: (s, detail) => {
        this.statusDetail = detail ?? '';
        if (s !== 'connecting') this.events.add('connection', detail ? `${s}: ${detail}` : s);
        for (const l of this.statusListeners) l(s, this.statusDetail);
      },
    });
    this.bridge.onPublish((states) => this.publish(states));
    this.bridge.onFrame((ids, modes, data) => this.applyFrame(ids, modes, data));
    this.bridge.onWarning((message) => this.events.add('error', message));
    this.store.on((e) => {
      if (e.kind === 'removed') this.events.add('agent', `${e.record.name} (${e.record.id}) removed (${e.reason})`);
      if (e.kind === 'owner') this.events.add('ownership', `${e.record.name}: ${e.previousOwnerId} → ${e.record.ownerId} (${e.reason})`);
    });
  }

  start(): void {
    this.link.start();
  }

  get ownerId(): string {
    return this.identity.ownerId;
  }

  onStatus(l: (s: LinkStatus, detail: string) => void): () => void {
    this.statusListeners.add(l);
    return () => this.statusListeners.delete(l);
  }

  onWorld(l: () => void): () => void {
    this.worldListeners.add(l);
    return () => this.worldListeners.delete(l);
  }

  private worldChanged(): void {
    this.world.version++;
    for (const l of this.worldListeners) l();
  }

  toEnu = (p: { lat: number; lon: number; alt?: number }): [number, number, number] => {
    const v = geodeticToEnu({ lat: p.lat, lon: p.lon, alt: p.alt ?? this.worldDescription.origin.alt ?? 0 }, this.worldDescription.origin);
    return [v[0], v[1], v[2]];
  };

  // ---- hub -> tab

  private attach(client: CamClient): void {
    this.worldDescription = client.world.origin.lat === 0 && client.world.origin.lon === 0 ? DEFAULT_WORLD : client.world;
    this.bridge.setWind(hostWind(client.world, client.hubNow(), 0.02)); // before any agent reaches the worker
    void this.simLink.connect(client); // its handlers first: own agents are settled before the store sees an event
    client.on('AgentAnnouncement', (a) => this.onAnnouncement(a));
    client.on('AgentState', (s) => this.onRemoteState(s));
    client.on('AgentStateBatch', (b) => {
      for (const s of b.states) this.onRemoteState(s);
    });
    client.onStateFrame((f) => {
      const now = performance.now();
      const hubNow = this.hubNow();
      for (let i = 0; i < f.count; i++) {
        if (this.store.applyFrameState(f, i, now)) this.drawAges.received(f.t[i], hubNow);
      }
      const c = this.stateFrames;
      c.frames++;
      c.states += f.count;
      c.applyMs += performance.now() - now;
    });
    client.on('AgentRemoved', (r) => this.onRemoved(r));
    client.on('OwnershipChanged', (o) => this.onOwnership(o));
    client.on('AgentCommand', (c) => this.onCommand(c.agentId, c.command));
    client.on('NoFlyZone', (z) => this.onZone(z));
    client.on('SarOperation', (o) => this.onOperation(o));
    client.on('ConvoyPlan', (p) => this.onConvoy(p));
    client.on('ConflictAdvisory', (a) => this.advisories.set(a, performance.now()));
    for (const l of this.clientListeners) l(client);
    client.onError((err) => this.events.add('error', err.message));
  }

  private onAnnouncement(a: AgentAnnouncement): void {
    const existing = this.store.get(a.id);
    if (existing?.owned && a.ownerId === this.ownerId) return; // our own echo
    const record = this.store.announce(a, a.epoch ?? 0, performance.now());
    if (!existing) this.events.add('agent', `${record.name} (${record.type}) announced by ${a.ownerId}`);
  }

  private onRemoteState(s: AgentState): void {
    const record = this.store.get(s.id);
    if (!record || record.owned) return;
    this.store.applyState(s, performance.now());
    this.drawAges.received(s.t, this.hubNow());
  }

  private onRemoved(r: AgentRemoved): void {
    this.store.remove(r.id, r.reason);
  }

  private onOwnership(o: OwnershipChanged): void {
    this.store.setOwner(o.id, o.ownerId, o.ownerKind, o.epoch, o.reason);
  }

  /** What the link adopts an agent handed (back) to this tab from: the last the store saw of it. */
  private lastKnown(id: string): AgentSnapshot | undefined {
    const record = this.store.get(id);
    if (!record) return undefined;
    return { announcement: record.announcement, state: record.state, ...(record.command ? { command: record.command } : {}) };
  }

  private onCommand(agentId: string, command: Command): void {
    const record = this.store.get(agentId);
    // For others' agents too: a SAR unit's search track is its waypoint command. Own agents: the link applies it.
    if (record) record.command = command;
  }

  /** A command the link applied to (or that was refused by) one of this tab's agents. */
  private commanded(c: AgentCommandMessage, err?: Error): void {
    const name = this.store.get(c.agentId)?.name ?? c.agentId;
    if (err) this.events.add('error', `${name} refused ${c.command.kind}: ${err.message}`);
    else this.events.add('command', `${name}: ${c.command.kind} from ${c.issuedBy === this.ownerId ? 'this tab' : c.issuedBy}`);
  }

  private onZone(z: NoFlyZone): void {
    this.world.zones.set(z.id, z);
    this.events.add('zone', `no-fly zone ${z.id} ${z.active ? 'active' : 'lifted'}${z.reason ? `: ${z.reason}` : ''}`);
    this.worldChanged();
  }

  private onOperation(o: SarOperation): void {
    this.world.operations.set(o.id, o);
    this.events.add('sar', `SAR ${o.name}: ${o.status}${o.coverage !== undefined ? ` (${Math.round(o.coverage * 100)} % covered)` : ''}`);
    this.worldChanged();
  }

  private onConvoy(p: ConvoyPlan): void {
    const previous = this.world.convoys.get(p.id);
    this.world.convoys.set(p.id, p);
    if (!previous || previous.status !== p.status || previous.revision !== p.revision) this.events.add('convoy', `convoy ${p.id}: ${p.status}, revision ${p.revision}`);
    this.worldChanged();
  }

  /** The world as the hub has it (first subscribe and after each reconnect): reconcile. */
  private applySnapshot(snap: WorldSnapshot): void {
    const now = performance.now();
    const inSnapshot = new Set(snap.agents.map((a) => a.announcement.id));
    // Remote agents the hub no longer has are gone; own agents stay (the link announces them again).
    for (const r of this.store.clearRemote((r) => r.owned || r.local === true || inSnapshot.has(r.id))) this.events.add('agent', `${r.name} no longer in the world`);
    for (const entry of snap.agents) {
      const a = entry.announcement;
      const existing = this.store.get(a.id);
      const mine = a.ownerId === this.ownerId;
      if (existing?.owned && !mine) {
        this.store.setOwner(a.id, a.ownerId, a.ownerKind, entry.epoch, 'snapshot');
        this.store.applyState(entry.state, now);
      } else if (existing?.owned && mine) {
        existing.epoch = entry.epoch;
      } else {
        this.store.announce(a, entry.epoch, now, entry.state, entry.command);
      }
    }
    this.world.clear();
    for (const z of snap.zones) this.world.zones.set(z.id, z);
    for (const o of snap.operations) this.world.operations.set(o.id, o);
    for (const p of snap.convoys) this.world.convoys.set(p.id, p);
    this.events.add('connection', `world snapshot: ${snap.agents.length} agents, ${snap.zones.length} zones, ${snap.convoys.length} convoys, ${snap.operations.length} SAR operations`);
    this.worldChanged();
  }

  // ---- worker -> tab

  /** Due states from the worker: kept for the panels, published by the link (epochs already on them). */
  private publish(states: AgentState[]): void {
    for (const s of states) {
      const record = this.store.get(s.id);
      if (!record?.owned) continue;
      record.state = s;
      if (record.mode !== s.mode) {
        record.mode = s.mode;
        record.version++;
      }
    }
    if (this.link.status === 'connected') this.simLink.publish(states);
  }

  private applyFrame(ids: readonly string[], modes: Uint8Array, data: Float64Array): void {
    const now = performance.now();
    for (let i = 0; i < ids.length; i++) {
      const record = this.store.get(ids[i]);
      if (!record?.owned) continue;
      const o = i * FRAME_STRIDE;
      record.track.push(
        { p: [data[o], data[o + 1], data[o + 2]], v: [data[o + 3], data[o + 4], data[o + 5]], a: [data[o + 6], data[o + 7], data[o + 8]], t: data[o + 9] },
        now,
      );
      this.store.touch(record, now);
      const mode = MODES[modes[i]];
      if (mode && record.mode !== mode) {
        record.mode = mode;
        record.version++;
      }
    }
  }

  /** Called every frame: forwards remote states to the worker (neighbours for convoy flight), every 100 ms. */
  /** Hub time now, ms (the system clock before the first connection). */
  hubNow(): number {
    return this.link.client?.hubNow() ?? Date.now();
  }

  tick(nowMs: number): void {
    if (nowMs - this.lastObserve < OBSERVE_EVERY_MS) return;
    this.lastObserve = nowMs;
    this.bridge.flushObserved();
  }

  // ---- tab actions (panels and __cam)

  private random(): number {
    // Spawn scatter only; not part of any simulation.
    this.rand = (this.rand * 16807) % 2147483647;
    return (this.rand - 1) / 2147483646;
  }

  defaultPosition(type: VehicleType): [number, number, number] {
    const a = this.random() * Math.PI * 2;
    const r = 60 + this.random() * 340;
    const z = type === 'vtol' ? 90 + this.random() * 60 : 35 + this.random() * 40;
    return [Math.round(r * Math.cos(a)), Math.round(r * Math.sin(a)), Math.round(z)];
  }

  async spawn(req: SpawnRequest): Promise<string> {
    this.link.require();
    if (req.type !== 'vtol' && req.type !== 'quadrotor') throw new Error(`spawn: type: must be 'vtol' or 'quadrotor', got ${JSON.stringify(req.type)}`);
    const position = req.position ?? this.defaultPosition(req.type);
    if (!Array.isArray(position) || position.length !== 3 || !position.every(Number.isFinite)) throw new Error('spawn: position: must be [east, north, up] finite numbers (metres)');
    const id = this.identity.nextAgentId(req.type === 'vtol' ? 'v' : 'q');
    const state = await this.bridge.spawn({ id, type: req.type, position: [position[0], position[1], position[2]], mode: position[2] > 0.5 ? 'hold' : 'landed' });
    const n = id.slice(id.lastIndexOf('.') + 1);
    const announcement: AgentAnnouncement = {
      id,
      type: req.type,
      ownerId: this.ownerId,
      ownerKind: 'tab',
      name: req.name ?? `${this.identity.name} ${req.type === 'vtol' ? 'VTOL' : 'Quad'} ${n.slice(1)}`,
      state,
    };
    const record = this.store.announce(announcement, 0, performance.now());
    try {
      const epoch = await this.simLink.announce(announcement);
      record.epoch = epoch;
      record.announcement = { ...announcement, epoch };
    } catch (err) {
      this.store.remove(id, 'refused');
      throw err;
    }
    this.events.add('agent', `spawned ${announcement.name} at [${position.map((v) => Math.round(v)).join(', ')}]`);
    return id;
  }

  /** Sends a command through the hub (which delivers it to the owner, maybe this tab). */
  async command(agentId: string, command: Command): Promise<void> {
    const message = { agentId, command, issuedBy: this.ownerId };
    const checked = validate('AgentCommand', AgentCommandSchema, message);
    if (!checked.ok) throw new Error(checked.error);
    await this.link.require().sendCommand(checked.value);
  }

  async remove(agentId: string): Promise<void> {
    const record = this.store.get(agentId);
    if (!record) throw new Error(`remove: no agent ${agentId}`);
    if (!record.owned) throw new Error(`remove: ${agentId} belongs to ${record.ownerId}; only its owner may remove it`);
    await this.simLink.remove(agentId, this.ownerId);
    this.store.remove(agentId, 'removed');
  }
}
