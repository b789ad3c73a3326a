import type { AgentState, Command, OwnerKind, VehicleType } from '@cam/protocol';
import { AgentLink, hostWind, type CamClient } from '@cam/client';
import { AgentHost, type SpawnSpec } from '@cam/sim';

// An AgentHost bound to the hub through an AgentLink: the agents it spawns are announced under this
// client's identity, stepped in real time and published at the host's rate; commands for them and
// convoy plans arrive from the hub, and other owners' states feed the convoy model as neighbours.
// This adds what a live runner asks of it: every agent's latest state, own and received.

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
  readonly link: AgentLink<AgentHost>;
  private readonly remote = new Map<string, AgentState>();
  private readonly offs: (() => void)[] = [];
  private readonly ownerKind: OwnerKind;
  private readonly warn: (message: string) => void;

  private constructor(options: LiveHostOptions) {
    this.client = options.client;
    this.ownerKind = options.ownerKind ?? 'service';
    // The world's wind (every owner flies in the same field).
    const dt = options.dt ?? 0.02;
    this.host = new AgentHost({ dt, publishHz: options.publishHz, seed: options.seed, ...hostWind(this.client.world, this.client.hubNow(), dt) });
    const warn = (this.warn = options.warn ?? ((m) => process.stderr.write(`${m}\n`)));
    this.link = new AgentLink(this.host, { ownerId: options.ownerId, ownerKind: this.ownerKind, warn });
    this.offs.push(
      this.client.on('AgentState', (s) => this.seen(s)),
      this.client.on('AgentStateBatch', (b) => {
        for (const s of b.states) this.seen(s);
      }),
      this.client.on('AgentRemoved', (r) => this.remote.delete(r.id)),
      this.client.onError((e) => warn(`hub: ${e.message}`)),
    );
  }

  /** Subscribes to what an owner needs and starts the real-time loop. */
  static async start(options: LiveHostOptions): Promise<LiveHost> {
    const live = new LiveHost(options);
    await live.link.connect(live.client);
    for (const a of live.client.lastSnapshot?.agents ?? []) live.seen(a.state);
    live.link.run(options.periodMs ?? 20);
    return live;
  }

  get ownerId(): string {
    return this.link.ownerId;
  }

  private seen(s: AgentState): void {
    if (!this.host.has(s.id)) this.remote.set(s.id, s);
  }

  /** Spawns an agent here at once (commands may follow synchronously) and announces it to the hub. */
  async spawn(spec: SpawnSpec, name: string): Promise<AgentState> {
    const state = this.host.spawn(spec);
    await this.link.announce({ id: spec.id, type: spec.type as VehicleType, ownerId: this.ownerId, ownerKind: this.ownerKind, name, state });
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
    this.link.stop();
    for (const off of this.offs) off();
    if (remove) {
      await Promise.all(this.link.owned().map((id) => this.link.remove(id).catch((e: Error) => this.warn(e.message))));
    }
    this.link.disconnect();
  }
}
