import type { AgentCommand, AgentState, GeoPoint, Vertiport, VertiportSite, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';
import { CamClient } from '@cam/client';
import type { FleetBus, VertiportBus } from './bus';
import { TaxiFleet, type TaxiFleetOptions } from './fleet';
import { VertiportService, type VertiportServiceOptions } from './service';

// The vertiport service and the taxi fleet as clients of the hub. The service (`cam vertiports --hub URL`)
// hears slot requests and vertiports announced by others, and answers with slots and vertiports; the fleet
// hears slots and states and answers with requests and ordinary commands. The hub clock is the clock.

/** Agent states as heard from the hub, newest per agent. */
class HeardStates {
  private readonly states = new Map<string, AgentState>();
  saw(s: AgentState): void {
    const known = this.states.get(s.id);
    if (!known || known.t <= s.t || known.seq < s.seq) this.states.set(s.id, s);
  }
  forget(id: string): void {
    this.states.delete(id);
  }
  get(id: string): AgentState | undefined {
    return this.states.get(id);
  }
}

class HubVertiportBus implements VertiportBus, FleetBus {
  constructor(private readonly client: CamClient, readonly ownerId: string, readonly origin: GeoPoint, private readonly heard: HeardStates, private readonly log: (m: string) => void) {}
  now(): number {
    return this.client.hubNow() / 1000;
  }
  state(id: string): AgentState | undefined {
    return this.heard.get(id);
  }
  publishVertiport(v: Vertiport): void {
    this.client.call('PublishVertiport', v).catch((e: Error) => this.warn(`Vertiport ${v.id} refused: ${e.message}`));
  }
  publishVertiportSlot(s: VertiportSlot): void {
    this.client.call('PublishVertiportSlot', s).catch((e: Error) => this.warn(`VertiportSlot ${s.requestId} refused: ${e.message}`));
  }
  requestVertiportSlot(r: VertiportSlotRequest): void {
    this.client.call('RequestVertiportSlot', r).catch((e: Error) => this.warn(`VertiportSlotRequest ${r.requestId} refused: ${e.message}`));
  }
  sendCommand(c: AgentCommand): void {
    this.client.sendCommand(c).catch((e: Error) => this.warn(`command for ${c.agentId} refused: ${e.message}`));
  }
  warn(message: string): void {
    this.log(message);
  }
}

interface Connection {
  url: string;
  ownerId: string;
  accessToken?: string;
  /** Loop period, ms (default 200). */
  periodMs?: number;
  log?: (message: string) => void;
}

async function connect(options: Connection, name: string): Promise<{ client: CamClient; bus: HubVertiportBus; heard: HeardStates; log: (m: string) => void }> {
  const log = options.log ?? ((m: string) => process.stderr.write(`${name}: ${m}\n`));
  const token = options.accessToken;
  const client = await CamClient.connect({ url: options.url, ownerId: options.ownerId, ownerKind: 'service', name, ...(token ? { accessToken: () => token } : {}) });
  const heard = new HeardStates();
  return { client, bus: new HubVertiportBus(client, options.ownerId, client.world.origin, heard, log), heard, log };
}

const guarded = (log: (m: string) => void) => (what: string, fn: () => void) => {
  try {
    fn();
  } catch (err) {
    log(`${what}: ${(err as Error).message}`);
  }
};

export interface RunningVertiportService {
  client: CamClient;
  service: VertiportService;
  close(): Promise<void>;
}

export async function startVertiportService(options: Connection & Omit<VertiportServiceOptions, 'sites'> & { sites: readonly VertiportSite[] }): Promise<RunningVertiportService> {
  const { client, bus, heard, log } = await connect(options, 'cam vertiports');
  const guard = guarded(log);
  const service = new VertiportService(bus, options);
  const offs = [
    client.on('AgentState', (s) => heard.saw(s)),
    client.on('AgentStateBatch', (b) => b.states.forEach((s) => heard.saw(s))),
    client.on('AgentRemoved', (r) => heard.forget(r.id)),
    client.on('VertiportSlotRequest', (r) => guard(`request ${r.requestId}`, () => service.onRequest(r))),
    client.on('Vertiport', (v) => guard(`vertiport ${v.id}`, () => service.onVertiport(v))),
  ];
  const snapshot = await client.subscribe({ topics: ['AgentState', 'AgentRemoved', 'VertiportSlotRequest', 'Vertiport'], batched: true });
  for (const a of snapshot.agents) heard.saw(a.state);
  // Announce at once to whoever listens now (the constructor's announcements went out before the subscription).
  for (const v of service.vertiports()) bus.publishVertiport(v);
  const timer = setInterval(() => guard('tick', () => service.tick()), options.periodMs ?? 200);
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

export interface RunningTaxiFleet {
  client: CamClient;
  fleet: TaxiFleet;
  close(): Promise<void>;
}

/** The taxi operator over the hub: it commands taxis someone else flies (a tab, a worker). */
export async function startTaxiFleet(options: Connection & Omit<TaxiFleetOptions, never>): Promise<RunningTaxiFleet> {
  const { client, bus, heard, log } = await connect(options, 'cam taxis');
  const guard = guarded(log);
  const offs = [
    client.on('AgentState', (s) => heard.saw(s)),
    client.on('AgentStateBatch', (b) => b.states.forEach((s) => heard.saw(s))),
    client.on('AgentRemoved', (r) => heard.forget(r.id)),
  ];
  const ids = options.taxis.map((t) => t.id);
  const snapshot = await client.subscribe({ topics: ['AgentState', 'AgentRemoved'], agentIds: ids, batched: true });
  for (const a of snapshot.agents) heard.saw(a.state);
  const fleet = new TaxiFleet(bus, options);
  offs.push(client.on('VertiportSlot', (s) => guard(`slot ${s.requestId}`, () => fleet.onSlot(s))));
  await client.subscribe({ topics: ['VertiportSlot'] });
  const timer = setInterval(() => guard('tick', () => fleet.tick()), options.periodMs ?? 200);
  return {
    client,
    fleet,
    async close() {
      clearInterval(timer);
      for (const off of offs) off();
      await client.close();
    },
  };
}
