import type { AgentCommand, AgentState, ConflictAdvisory, GeoPoint, VehicleType } from '@cam/protocol';
import { CamClient } from '@cam/client';
import type { ServiceBus } from './bus';
import { ConflictService, type ConflictServiceOptions, type TrafficAgentView } from './conflicts';
import { envAccessToken } from '../auth/env-token';

// The conflict service as its own client of the hub (`cam conflicts --hub URL`): it hears states,
// announcements, commands and convoy plans through the hub, and answers with ordinary AgentCommands.
// States arrive at different times from different owners; each is extrapolated along its velocity
// from when it was received (at most `maxExtrapolation` s), so a cycle compares them at one instant.
// Each advisory goes to the hub (PublishConflictAdvisory), which relays it to ConflictAdvisory subscribers.

export interface StartConflictServiceOptions {
  url: string;
  ownerId?: string;
  conflicts: ConflictServiceOptions;
  maxExtrapolation?: number;
  /** Each advisory, besides its publication on the hub (the CLI prints it). */
  onAdvisory?: (advisory: ConflictAdvisory) => void;
  /** Publish advisories to the hub (default true). */
  publish?: boolean;
  log?: (message: string) => void;
}

export interface RunningConflictService {
  client: CamClient;
  service: ConflictService;
  close(): Promise<void>;
}

interface Seen {
  state: AgentState;
  /** Local clock, ms, when it arrived. */
  at: number;
}

class ConflictBus implements ServiceBus {
  constructor(
    private readonly client: CamClient,
    readonly ownerId: string,
    readonly origin: GeoPoint,
    private readonly log: (m: string) => void,
  ) {}
  now(): number {
    return this.client.hubNow() / 1000;
  }
  state(): AgentState | undefined {
    return undefined;
  }
  publishConvoyPlan(): void {
    this.warn('the conflict service publishes no convoy plans');
  }
  publishNoFlyZone(): void {
    this.warn('the conflict service publishes no zones');
  }
  publishSarOperation(): void {
    this.warn('the conflict service publishes no SAR operations');
  }
  sendCommand(command: AgentCommand): void {
    this.client.sendCommand(command).catch((e: Error) => this.warn(`command for ${command.agentId} refused: ${e.message}`));
  }
  warn(message: string): void {
    this.log(message);
  }
}

export async function startConflictService(options: StartConflictServiceOptions): Promise<RunningConflictService> {
  const ownerId = options.ownerId ?? 'cam-conflicts';
  const log = options.log ?? ((m: string) => process.stderr.write(`cam conflicts: ${m}\n`));
  const client = await CamClient.connect({ url: options.url, ownerId, ownerKind: 'service', name: 'CAM conflict service', ...envAccessToken() });
  const bus = new ConflictBus(client, ownerId, client.world.origin, log);
  const publish = options.publish ?? true;
  const service = new ConflictService(bus, options.conflicts, (a) => {
    // One connection keeps the calls in order, so subscribers see the cycles in order.
    if (publish) client.publishConflictAdvisory(a).catch((e: Error) => log(`advisory at t=${a.t} refused: ${e.message}`));
    options.onAdvisory?.(a);
  });
  const maxAge = (options.maxExtrapolation ?? 1) * 1000;
  const states = new Map<string, Seen>();
  const types = new Map<string, VehicleType>();

  const saw = (s: AgentState) => states.set(s.id, { state: s, at: Date.now() });
  const offs = [
    client.on('AgentState', saw),
    client.on('AgentStateBatch', (b) => b.states.forEach(saw)),
    client.on('AgentAnnouncement', (a) => {
      types.set(a.id, a.type);
      saw(a.state);
    }),
    client.on('AgentRemoved', (r) => {
      states.delete(r.id);
      types.delete(r.id);
      service.forget(r.id);
    }),
    client.on('AgentCommand', (c) => service.track(c.agentId, c.command, c.issuedBy)),
    client.on('ConvoyPlan', (p) => service.onConvoyPlan(p)),
  ];
  const snapshot = await client.subscribe({ topics: ['AgentState', 'AgentAnnouncement', 'AgentRemoved', 'AgentCommand', 'ConvoyPlan'], batched: true });
  for (const a of snapshot.agents) {
    types.set(a.announcement.id, a.announcement.type);
    saw(a.state);
    if (a.command) service.track(a.announcement.id, a.command, 'snapshot');
  }
  for (const p of snapshot.convoys) service.onConvoyPlan(p);

  const cycle = () => {
    const now = Date.now();
    const views: TrafficAgentView[] = [];
    for (const [id, seen] of states) {
      const type = types.get(id);
      if (!type) continue;
      const age = Math.min(Math.max(0, now - seen.at), maxAge) / 1000;
      const s = seen.state;
      const position: AgentState['position'] = [s.position[0] + s.velocity[0] * age, s.position[1] + s.velocity[1] * age, s.position[2] + s.velocity[2] * age];
      views.push({ id, type, state: { ...s, position } });
    }
    try {
      service.tick(views);
    } catch (err) {
      log(`cycle: ${(err as Error).message}`);
    }
  };
  // Tick faster than the period: the service runs a cycle when one is due on the hub clock.
  const timer = setInterval(cycle, Math.max(50, (options.conflicts.period * 1000) / 4));

  return {
    client,
    service,
    async close() {
      clearInterval(timer);
      for (const off of offs) off();
      await client.close();
    },
  };
}
