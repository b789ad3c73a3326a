import type { AgentCommand, AgentState, ConvoyPlan, GeoPoint, NoFlyZone, SarOperation, Vec3, Vertiport, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';
import type { AgentHost } from '@cam/sim';
import type { ServiceBus } from '../services/bus';
import type { FleetBus, VertiportBus } from '../vertiports/bus';

// The services' bus inside one process: publications are queued and delivered in order when the runner
// drains the queue, so the run is deterministic and no handler runs inside another.

export type Publication =
  | { topic: 'ConvoyPlan'; value: ConvoyPlan }
  | { topic: 'NoFlyZone'; value: NoFlyZone }
  | { topic: 'SarOperation'; value: SarOperation }
  | { topic: 'AgentCommand'; value: AgentCommand }
  | { topic: 'Vertiport'; value: Vertiport }
  | { topic: 'VertiportSlotRequest'; value: VertiportSlotRequest }
  | { topic: 'VertiportSlot'; value: VertiportSlot }
  | { topic: 'Spawn'; value: { ids: string[]; base: Vec3 } };

export class InProcessBus implements ServiceBus, VertiportBus, FleetBus {
  readonly queue: Publication[] = [];
  readonly warnings: string[] = [];

  constructor(readonly ownerId: string, readonly origin: GeoPoint, private readonly host: AgentHost) {}

  now(): number {
    return this.host.time;
  }
  state(id: string): AgentState | undefined {
    return this.host.state(id);
  }
  publishConvoyPlan(value: ConvoyPlan): void {
    this.queue.push({ topic: 'ConvoyPlan', value });
  }
  publishNoFlyZone(value: NoFlyZone): void {
    this.queue.push({ topic: 'NoFlyZone', value });
  }
  publishSarOperation(value: SarOperation): void {
    this.queue.push({ topic: 'SarOperation', value });
  }
  sendCommand(value: AgentCommand): void {
    this.queue.push({ topic: 'AgentCommand', value });
  }
  publishVertiport(value: Vertiport): void {
    this.queue.push({ topic: 'Vertiport', value: { ...value, issuedBy: this.ownerId } });
  }
  publishVertiportSlot(value: VertiportSlot): void {
    this.queue.push({ topic: 'VertiportSlot', value: { ...value, issuedBy: this.ownerId } });
  }
  requestVertiportSlot(value: VertiportSlotRequest): void {
    this.queue.push({ topic: 'VertiportSlotRequest', value: { ...value, issuedBy: this.ownerId } });
  }
  spawnUnits(ids: string[], base: Vec3): void {
    // Spawned at once so the service can command them in the same breath.
    ids.forEach((id, i) => {
      if (!this.host.has(id)) this.host.spawn({ id, type: 'quadrotor', position: [base[0] + 25 * i, base[1], base[2]] });
    });
    this.queue.push({ topic: 'Spawn', value: { ids, base } });
  }
  warn(message: string): void {
    this.warnings.push(`t=${this.host.time.toFixed(2)} s: ${message}`);
  }
}
