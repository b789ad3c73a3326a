import { hostname } from 'node:os';
import { AgentLink, CamClient, MAX_UNCONFIRMED, hostWind, type CamProtocol } from '@cam/client';
import { AgentHost } from '@cam/sim';
import { catchUp, MAX_CATCH_UP_S } from './catchup';

// The headless worker: a hub client (ownerKind 'worker', Hello.capacity) that flies the agents the hub
// hands it (AdoptAgents) exactly as a tab would, through the same AgentLink: an AgentHost stepped in
// real time, states published at its rate under the agent's epoch, commands and convoy plans obeyed,
// neighbours observed. An old hand-over is first flown forward (catchup.ts). It lets go of an agent
// when the hub gives it to someone else (OwnershipChanged with a higher epoch) or removes it. Its connection does not use stateful reconnect: a worker that dies is noticed at once, and its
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
  /** Waits before each attempt to connect again after the hub closed it, ms (default 250, 1000, 2000, 5000 ...). */
  retryDelaysMs?: readonly number[];
}

export class HeadlessWorker {
  /** Built once connected: it flies in the wind of the world the hub describes. */
  private flying!: AgentHost;
  readonly ownerId: string;
  readonly capacity: number;
  private client!: CamClient;
  private link!: AgentLink<AgentHost>;
  private readonly log: (message: string) => void;
  private errors = 0;
  private closing = false;
  private rejoining = false;
  /** The hub's proof of this worker's ownerId, kept for every later connection of this worker. */
  private ownerToken: string | undefined;

  private constructor(private readonly options: WorkerOptions) {
    this.ownerId = options.ownerId ?? `worker-${hostname().replace(/[^A-Za-z0-9._:@-]/g, '-')}-${process.pid}`;
    this.capacity = options.capacity ?? 1_000;
    this.log = options.log ?? ((m) => process.stderr.write(`${m}\n`));
  }

  static async start(options: WorkerOptions): Promise<HeadlessWorker> {
    const worker = new HeadlessWorker(options);
    await worker.connect();
    return worker;
  }

  get host(): AgentHost {
    return this.flying;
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
    this.closing = true;
    this.link.disconnect();
    for (const id of this.host.ids()) this.host.remove(id);
    await this.client.close();
  }

  private async connect(): Promise<void> {
    const o = this.options;
    const client = await this.open();
    const dt = o.dt ?? 0.02;
    const wind = hostWind(client.world, client.hubNow(), dt);
    this.flying = new AgentHost({ dt, publishHz: o.publishHz, ...wind });
    const maxCatchUp = o.maxCatchUpSeconds ?? MAX_CATCH_UP_S;
    this.link = new AgentLink(this.host, {
      ownerId: this.ownerId,
      ownerKind: 'worker',
      dropWhenOffline: true,
      catchUp: (snapshot, age) => catchUp(snapshot, age, this.host.dt, maxCatchUp, { wind: wind.wind, nowTick: this.host.tick }).snapshot,
      warn: (m) => this.warn(m),
      log: this.log,
    });
    await this.fly(client);
  }

  /** A connection to the hub as this worker. */
  private open(): Promise<CamClient> {
    const o = this.options;
    return CamClient.connect({
      url: o.url,
      ownerId: this.ownerId,
      ownerKind: 'worker',
      ...(this.ownerToken !== undefined ? { ownerToken: this.ownerToken } : {}),
      onOwnerToken: (token) => (this.ownerToken = token),
      name: o.name ?? `Worker ${this.ownerId}`,
      capacity: this.capacity,
      statefulReconnect: false,
      logLevel: 'error',
      // Live agents: the newest states matter, a backlog behind a slow hub does not.
      statesInFlight: MAX_UNCONFIRMED,
      ...(o.protocol ? { protocol: o.protocol } : {}),
      ...(o.accessToken ? { accessToken: () => o.accessToken ?? '' } : {}),
    });
  }

  /** Flies through a (new) connection; the hub hands held agents to it on Hello. */
  private async fly(client: CamClient): Promise<void> {
    this.client = client;
    client.onError((e) => this.warn(`hub: ${e.message}`));
    client.onStatus((status) => {
      if (status === 'disconnected' && client === this.client && !this.closing) void this.rejoin();
    });
    await this.link.connect(client);
    this.link.run(this.options.periodMs ?? 20);
  }

  /** The hub closed the connection for good (the client's own reconnect gave up or was not offered). */
  private async rejoin(): Promise<void> {
    if (this.rejoining) return;
    this.rejoining = true;
    const delays = this.options.retryDelaysMs ?? [250, 1_000, 2_000, 5_000];
    this.log(`${this.ownerId}: the hub closed the connection; connecting again`);
    try {
      for (let attempt = 0; !this.closing; attempt++) {
        await new Promise((resolve) => setTimeout(resolve, delays[Math.min(attempt, delays.length - 1)]));
        if (this.closing) return;
        try {
          this.link.disconnect();
          await this.fly(await this.open());
          this.log(`${this.ownerId}: connected again (${this.client.connectionId})`);
          return;
        } catch (error) {
          this.warn(`connecting again failed: ${(error as Error).message}`);
        }
      }
    } finally {
      this.rejoining = false;
    }
  }

  private warn(message: string): void {
    // A burst of refusals (say, right after a reclaim) is one problem, not a thousand lines.
    if (this.errors++ % 50 === 0) this.log(`${this.ownerId}: ${message}`);
  }
}
