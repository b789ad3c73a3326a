import type { AgentCommand, AgentState, ConvoyPlan, GeoPoint, NoFlyZone, SarOperation, Vec3 } from '@cam/protocol';
import type { CamClient } from '@cam/client';
import type { LeaseGate, ServiceBus } from '../services/bus';
import type { LiveHost } from './host';

// The services' bus over the hub: hub clock, agent states as received, publications through the client.

export class HubBus implements ServiceBus {
  private readonly states = new Map<string, AgentState>();
  /** Announcements of units still in flight: commands for them wait, else the hub does not know them yet. */
  private readonly announcing = new Map<string, Promise<void>>();

  constructor(
    private readonly client: CamClient,
    readonly ownerId: string,
    readonly origin: GeoPoint,
    private readonly units: LiveHost | null,
    private readonly log: (message: string) => void,
    readonly leases?: LeaseGate,
  ) {}

  /** Records a received state (the services' view of the world). */
  saw(state: AgentState): void {
    const known = this.states.get(state.id);
    if (!known || known.t <= state.t || known.seq < state.seq) this.states.set(state.id, state);
  }

  forget(id: string): void {
    this.states.delete(id);
  }

  now(): number {
    return this.client.hubNow() / 1000;
  }
  state(id: string): AgentState | undefined {
    return this.units?.host.state(id) ?? this.states.get(id);
  }
  publishConvoyPlan(plan: ConvoyPlan): void {
    this.client.publishConvoyPlan(plan).catch((e: Error) => this.warn(`ConvoyPlan ${plan.id} refused: ${e.message}`));
  }
  publishNoFlyZone(zone: NoFlyZone): void {
    this.client.publishNoFlyZone(zone).catch((e: Error) => this.warn(`NoFlyZone ${zone.id} refused: ${e.message}`));
  }
  publishSarOperation(op: SarOperation): void {
    this.client.publishSarOperation(op).catch((e: Error) => this.warn(`SarOperation ${op.id} refused: ${e.message}`));
  }
  sendCommand(command: AgentCommand): void {
    const send = () => this.client.sendCommand(command).catch((e: Error) => this.warn(`command for ${command.agentId} refused: ${e.message}`));
    const pending = this.announcing.get(command.agentId);
    if (pending) void pending.then(send);
    else void send();
  }
  spawnUnits(ids: string[], base: Vec3): void {
    if (!this.units) {
      this.warn('cannot spawn SAR units: this services process flies no agents');
      return;
    }
    const units = this.units;
    ids.forEach((id, i) => {
      // Synchronous spawn so the service can command them at once; the announcement follows.
      const position: Vec3 = [base[0] + 25 * i, base[1], base[2]];
      const done = units
        .spawn({ id, type: 'quadrotor', position }, `SAR drone ${id}`)
        .then(() => undefined)
        .catch((e: Error) => this.warn(`announcing ${id} refused: ${e.message}`))
        .finally(() => this.announcing.delete(id));
      this.announcing.set(id, done);
    });
  }
  warn(message: string): void {
    this.log(message);
  }
}
