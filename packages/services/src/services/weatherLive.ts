import type { AgentCommand, AgentState, GeoPoint, NoFlyZone } from '@cam/protocol';
import { CamClient } from '@cam/client';
import type { ServiceBus } from './bus';
import { type HazardCell, WeatherService, type WeatherServiceOptions } from './weather';
import { envAccessToken } from '../auth/env-token';

// The weather service as its own client of the hub (`cam weather --hub URL --scenario file`): it hears
// convoy plans and states, and closes airspace ahead of moving hazard cells with ordinary NoFlyZones, which
// the convoy service (`cam services`) reroutes around. Cell start times count from when the service starts.

export interface StartWeatherServiceOptions {
  url: string;
  ownerId?: string;
  /** Cells with `start` in seconds after the service starts. */
  cells: readonly HazardCell[];
  weather?: WeatherServiceOptions;
  periodMs?: number;
  log?: (message: string) => void;
}

export interface RunningWeatherService {
  client: CamClient;
  service: WeatherService;
  close(): Promise<void>;
}

class WeatherBus implements ServiceBus {
  readonly states = new Map<string, AgentState>();
  constructor(private readonly client: CamClient, readonly ownerId: string, readonly origin: GeoPoint, private readonly log: (m: string) => void) {}
  now(): number {
    return this.client.hubNow() / 1000;
  }
  state(id: string): AgentState | undefined {
    return this.states.get(id);
  }
  publishConvoyPlan(): void {
    this.warn('the weather service publishes no convoy plans');
  }
  publishNoFlyZone(zone: NoFlyZone): void {
    this.client.publishNoFlyZone(zone).catch((e: Error) => this.warn(`NoFlyZone ${zone.id} refused: ${e.message}`));
  }
  publishSarOperation(): void {
    this.warn('the weather service publishes no SAR operations');
  }
  sendCommand(command: AgentCommand): void {
    this.warn(`the weather service sends no commands (${command.agentId})`);
  }
  warn(message: string): void {
    this.log(message);
  }
}

export async function startWeatherService(options: StartWeatherServiceOptions): Promise<RunningWeatherService> {
  const ownerId = options.ownerId ?? 'cam-weather';
  const log = options.log ?? ((m: string) => process.stderr.write(`cam weather: ${m}\n`));
  const client = await CamClient.connect({ url: options.url, ownerId, ownerKind: 'service', name: 'CAM weather service', ...envAccessToken() });
  const bus = new WeatherBus(client, ownerId, client.world.origin, log);
  const t0 = bus.now();
  const service = new WeatherService(bus, options.cells.map((c) => ({ ...c, start: t0 + c.start })), options.weather);
  const saw = (s: AgentState) => bus.states.set(s.id, s);
  const offs = [
    client.on('AgentState', saw),
    client.on('AgentStateBatch', (b) => b.states.forEach(saw)),
    client.on('AgentRemoved', (r) => bus.states.delete(r.id)),
    client.on('ConvoyPlan', (p) => service.onConvoyPlan(p)),
  ];
  const snapshot = await client.subscribe({ topics: ['AgentState', 'AgentRemoved', 'ConvoyPlan'], batched: true });
  for (const a of snapshot.agents) saw(a.state);
  for (const p of snapshot.convoys) service.onConvoyPlan(p);
  const timer = setInterval(() => {
    try {
      service.tick();
    } catch (err) {
      log(`tick: ${(err as Error).message}`);
    }
  }, options.periodMs ?? 200);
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
