import type { AgentState, Command, ConvoyPlan, OwnerKind, VehicleType } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { AgentHost, type SpawnSpec } from '@cam/sim';

// An AgentHost bound to the hub: the agents it spawns are announced under this client's identity, stepped in
// real time, published at the host's rate; commands for them and convoy plans arrive from the hub, and other
// owners' states feed the convoy model as neighbours. The same job a browser tab does for its agents.

export interface LiveHostOptions {
  client: CamClient;
  /** The identity the client said Hello with: announcements carry it. */
  ownerId: string;
  /** The ownerKind the client said Hello with (default 'service'). */
  ownerKind?: OwnerKind;
  dt?: number;
  publishHz?: number;
  seed?: number;
  /** Real-time loop period, ms (default 20). */
  periodMs?: number;
  /** Called with problems (refused publications, bad commands); the host keeps running. */
  warn?: (message: string) => void;
}

export class LiveHost {
  readonly host: AgentHost;
  readonly client: CamClient;
  private readonly names = new Map<string, string>();
  private readonly remote = new Map<string, AgentState>();
  private timer: NodeJS.Timeout | null = null;
  private last = 0;
  private readonly offs: (() => void)[] = [];
  private readonly warn: (message: string) => void;

  private constructor(private readonly options: LiveHostOptions) {
    this.client = options.client;
    this.host = new AgentHost({ dt: options.dt, publishHz: options.publishHz, seed: options.seed });
    this.warn = options.warn ?? ((m) => process.stderr.write(`${m}\n`));
  }

  /** Subscribes to what an owner needs and starts the real-time loop. */
  static async start(options: LiveHostOptions): Promise<LiveHost> {
    const live = new LiveHost(options);
    await live.bind();
    return live;
  }

  private async bind(): Promise<void> {
    const { client, host } = this;
    this.offs.push(
      client.on('AgentCommand', (c) => {
        if (!host.has(c.agentId)) return;
        try {
          host.command(c.agentId, c.command);
        } catch (err) {
          this.warn(`command for ${c.agentId} refused: ${(err as Error).message}`);
        }
      }),
      client.on('ConvoyPlan', (plan) => this.setConvoy(plan)),
      client.on('AgentState', (s) => this.observe(s)),
      client.on('AgentStateBatch', (b) => {
        for (const s of b.states) this.observe(s);
      }),
      client.on('AgentRemoved', (r) => {
        this.remote.delete(r.id);
        host.forget(r.id);
      }),
      client.on('OwnershipChanged', (o) => {
        // Someone else owns it now (a reclaim or an operator): stop flying our copy.
        if (host.has(o.id) && o.ownerId !== this.ownerId) host.remove(o.id);
      }),
      client.onError((e) => this.warn(`hub: ${e.message}`)),
    );
    const snapshot = await client.subscribe({ topics: ['AgentState', 'ConvoyPlan', 'AgentRemoved', 'OwnershipChanged'], batched: true });
    for (const plan of snapshot.convoys) this.setConvoy(plan);
    for (const a of snapshot.agents) if (!host.has(a.announcement.id)) this.observe(a.state);
    this.last = performance.now();
    this.timer = setInterval(() => this.loop(), this.options.periodMs ?? 20);
  }

  get ownerId(): string {
    return this.options.ownerId;
  }

  private observe(s: AgentState): void {
    if (this.host.has(s.id)) return;
    this.remote.set(s.id, s);
    this.host.observe([s]);
  }

  private setConvoy(plan: ConvoyPlan): void {
    try {
      this.host.setConvoy(plan);
    } catch (err) {
      this.warn(`convoy plan ${plan.id} refused: ${(err as Error).message}`);
    }
  }

  private loop(): void {
    const now = performance.now();
    const elapsed = (now - this.last) / 1000;
    this.last = now;
    this.host.advance(elapsed);
    const due = this.host.takeDue();
    if (due.length === 0) return;
    try {
      this.client.publishStates(due);
    } catch (err) {
      this.warn(`publish refused: ${(err as Error).message}`);
    }
  }

  /** Spawns an agent here and announces it to the hub. */
  async spawn(spec: SpawnSpec, name: string): Promise<AgentState> {
    const state = this.host.spawn(spec);
    this.names.set(spec.id, name);
    const { epoch } = await this.client.announce({ id: spec.id, type: spec.type as VehicleType, ownerId: this.ownerId, ownerKind: this.options.ownerKind ?? 'service', name, state });
    this.host.setEpoch(spec.id, epoch);
    return state;
  }

  command(id: string, command: Command): void {
    this.host.command(id, command);
  }

  /** The freshest state of any agent: our own from the host, others as received. */
  state(id: string): AgentState | undefined {
    return this.host.state(id) ?? this.remote.get(id);
  }

  /** Every agent's latest state: own and received. */
  allStates(): AgentState[] {
    const own = this.host.states();
    const ids = new Set(own.map((s) => s.id));
    return [...own, ...[...this.remote.values()].filter((s) => !ids.has(s.id))];
  }

  /** Stops the loop; with `remove`, takes the agents out of the world first (else a worker adopts them). */
  async stop(remove: boolean): Promise<void> {
    if (this.timer) clearInterval(this.timer);
    this.timer = null;
    for (const off of this.offs) off();
    if (remove) {
      await Promise.all(this.host.ids().map((id) => this.client.removeAgent({ id, reason: 'removed' }).catch((e: Error) => this.warn(e.message))));
    }
  }
}
