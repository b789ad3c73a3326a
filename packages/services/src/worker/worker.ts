import { hostname } from 'node:os';
import { CamClient, type CamProtocol } from '@cam/client';
import type { AdoptAgents, AgentState, ConvoyPlan } from '@cam/protocol';
import { AgentHost } from '@cam/sim';
import { catchUp, MAX_CATCH_UP_S, snapshotAge } from './catchup';

// The headless worker: a hub client (ownerKind 'worker', Hello.capacity) that flies the agents the hub
// hands it (AdoptAgents) exactly as a tab would: an AgentHost stepped in real time, states published
// at its rate under the agent's epoch, commands and convoy plans obeyed, neighbours observed. It lets
// go of an agent when the hub gives it to someone else (OwnershipChanged with a higher epoch) or removes
// it. Its connection does not use stateful reconnect: a worker that dies is noticed at once, and its
// agents move on to another worker.

export interface WorkerOptions {
  /** The hub's /hub URL. */
  url: string;
  /** Stable for this process; default worker-<host>-<pid>. */
  ownerId?: string;
  name?: string;
  /** How many agents it will adopt (default 1000). */
  capacity?: number;
  protocol?: CamProtocol;
  dt?: number;
  publishHz?: number;
  /** Real-time loop period, ms (default 20). */
  periodMs?: number;
  /** Longest catch-up flight of an old snapshot, s (default 30). */
  maxCatchUpSeconds?: number;
  /** Bearer token for a hub that authenticates (the CLI passes CAM_TOKEN). */
  accessToken?: string;
  log?: (message: string) => void;
}

interface Held {
  epoch: number;
  /** Published t = host time + this: the agent's clock goes on from its previous owner's. */
  tOffset: number;
}

export class HeadlessWorker {
  readonly host: AgentHost;
  readonly ownerId: string;
  readonly capacity: number;
  private client!: CamClient;
  private readonly held = new Map<string, Held>();
  /** Highest epoch seen per agent with its owner, so a late hand-over cannot undo a newer one. */
  private readonly latest = new Map<string, { epoch: number; ownerId: string }>();
  private timer: NodeJS.Timeout | null = null;
  private last = 0;
  private readonly log: (message: string) => void;
  private errors = 0;

  private constructor(private readonly options: WorkerOptions) {
    this.ownerId = options.ownerId ?? `worker-${hostname().replace(/[^A-Za-z0-9._:@-]/g, '-')}-${process.pid}`;
    this.capacity = options.capacity ?? 1_000;
    this.host = new AgentHost({ dt: options.dt, publishHz: options.publishHz });
    this.log = options.log ?? ((m) => process.stderr.write(`${m}\n`));
  }

  static async start(options: WorkerOptions): Promise<HeadlessWorker> {
    const worker = new HeadlessWorker(options);
    await worker.connect();
    return worker;
  }

  /** Ids of the agents flown here now. */
  owned(): string[] {
    return this.host.ids();
  }

  get connectionId(): string {
    return this.client.connectionId;
  }

  /** Stops flying and closes cleanly: the hub gives the agents to another worker at once. */
  async close(): Promise<void> {
    if (this.timer) clearInterval(this.timer);
    this.timer = null;
    for (const id of this.host.ids()) this.host.remove(id);
    this.held.clear();
    await this.client.close();
  }

  private async connect(): Promise<void> {
    const o = this.options;
    this.client = await CamClient.connect({
      url: o.url,
      ownerId: this.ownerId,
      ownerKind: 'worker',
      name: o.name ?? `Worker ${this.ownerId}`,
      capacity: this.capacity,
      statefulReconnect: false,
      logLevel: 'error',
      ...(o.protocol ? { protocol: o.protocol } : {}),
      ...(o.accessToken ? { accessToken: () => o.accessToken ?? '' } : {}),
    });
    const { client, host } = this;
    client.on('AgentCommand', (c) => {
      if (!host.has(c.agentId)) return;
      try {
        host.command(c.agentId, c.command);
      } catch (error) {
        this.warn(`command for ${c.agentId} refused: ${(error as Error).message}`);
      }
    });
    client.on('OwnershipChanged', (o) => this.ownershipChanged(o.id, o.ownerId, o.epoch));
    client.on('AgentRemoved', (r) => {
      this.drop(r.id);
      this.latest.delete(r.id);
      host.forget(r.id);
    });
    client.on('ConvoyPlan', (plan) => this.setConvoy(plan));
    client.on('AgentStateBatch', (b) => this.observe(b.states));
    client.on('AgentState', (s) => this.observe([s]));
    client.onError((e) => this.warn(`hub: ${e.message}`));
    client.onStatus((status) => {
      // Off the hub, this worker owns nothing: the hub has handed its agents on already.
      if (status !== 'connected') for (const id of host.ids()) this.drop(id);
    });
    const snapshot = await client.subscribe({ topics: ['AgentState', 'OwnershipChanged', 'AgentRemoved', 'ConvoyPlan'], batched: true });
    for (const a of snapshot.agents) this.note(a.announcement.id, a.epoch, a.announcement.ownerId);
    for (const plan of snapshot.convoys) this.setConvoy(plan);
    this.observe(snapshot.agents.filter((a) => a.announcement.ownerId !== this.ownerId).map((a) => a.state));
    client.onAdopt((adoption) => this.adopt(adoption));
    this.last = performance.now();
    this.timer = setInterval(() => this.loop(), this.options.periodMs ?? 20);
  }

  private adopt(adoption: AdoptAgents): void {
    const now = this.client.hubNow();
    for (const snapshot of adoption.agents) {
      const id = snapshot.announcement.id;
      const epoch = snapshot.announcement.epoch ?? 0;
      const newer = this.latest.get(id);
      if (newer && newer.epoch > epoch && newer.ownerId !== this.ownerId) continue; // already moved on
      this.note(id, epoch, this.ownerId);
      try {
        const age = snapshotAge(snapshot, now, adoption.hubTime);
        const { snapshot: flown } = catchUp(snapshot, age, this.host.dt, this.options.maxCatchUpSeconds ?? MAX_CATCH_UP_S);
        if (this.host.has(id)) this.host.remove(id);
        this.host.adopt(flown);
        this.host.setEpoch(id, epoch);
        // The agent's clock goes on from its previous owner's, advanced by the real time that passed.
        this.held.set(id, { epoch, tOffset: snapshot.state.t + age - this.host.time });
      } catch (error) {
        this.warn(`cannot adopt ${id}: ${(error as Error).message}`);
      }
    }
    this.log(`${this.ownerId}: adopted ${adoption.agents.length} agents (${adoption.reason}); flying ${this.host.ids().length}`);
  }

  private ownershipChanged(id: string, ownerId: string, epoch: number): void {
    this.note(id, epoch, ownerId);
    const mine = this.held.get(id);
    if (mine && ownerId !== this.ownerId && epoch > mine.epoch) this.drop(id);
  }

  private note(id: string, epoch: number, ownerId: string): void {
    const known = this.latest.get(id);
    if (!known || epoch >= known.epoch) this.latest.set(id, { epoch, ownerId });
  }

  private drop(id: string): void {
    this.host.remove(id);
    this.held.delete(id);
  }

  private observe(states: readonly AgentState[]): void {
    const others = states.filter((s) => !this.host.has(s.id));
    if (others.length > 0) this.host.observe(others);
  }

  private setConvoy(plan: ConvoyPlan): void {
    try {
      this.host.setConvoy(plan);
    } catch (error) {
      this.warn(`convoy plan ${plan.id} refused: ${(error as Error).message}`);
    }
  }

  private loop(): void {
    const now = performance.now();
    const elapsed = (now - this.last) / 1000;
    this.last = now;
    if (this.host.ids().length === 0) return;
    this.host.advance(elapsed);
    const due = this.host.takeDue();
    if (due.length === 0 || this.client.status !== 'connected') return;
    for (const s of due) {
      const held = this.held.get(s.id);
      if (held) s.t = Math.max(0, s.t + held.tOffset);
    }
    try {
      this.client.publishStates(due);
    } catch (error) {
      this.warn(`publish refused: ${(error as Error).message}`);
    }
  }

  private warn(message: string): void {
    // A burst of refusals (say, right after a reclaim) is one problem, not a thousand lines.
    if (this.errors++ % 50 === 0) this.log(`${this.ownerId}: ${message}`);
  }
}
