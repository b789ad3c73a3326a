import type { AgentCommand, AgentState, ConvoyPlan, GeoPoint, LeaseKind, NoFlyZone, SarOperation, Vec3 } from '@cam/protocol';

// What a service needs from the world, whether it runs inside the scenario runner (one process, simulation
// time) or as a client of the hub (real time): a clock, what it knows of agents, and a way to publish.

export interface ServiceBus {
  /** The identity the service publishes under (AgentCommand.issuedBy, NoFlyZone.issuedBy). */
  readonly ownerId: string;
  /** The world origin: geographic areas become local ENU around it. */
  readonly origin: GeoPoint;
  /** The current time, seconds (simulation time in process, hub clock live). */
  now(): number;
  /** The latest known state of an agent. */
  state(id: string): AgentState | undefined;
  publishConvoyPlan(plan: ConvoyPlan): void;
  publishNoFlyZone(zone: NoFlyZone): void;
  publishSarOperation(op: SarOperation): void;
  sendCommand(command: AgentCommand): void;
  /** Brings new SAR quadrotors into the world at `base` (the bus's owner flies them). Returns their ids. */
  spawnUnits?(ids: string[], base: Vec3): void;
  /** Reports problems the service met (bad input from others); the service keeps running. */
  warn(message: string): void;
  /** Service leases (several instances on one hub): absent in one process, where this service handles everything. */
  readonly leases?: LeaseGate;
}

/** Exactly one service instance handles an operation or a convoy: the one that holds its lease. */
export interface LeaseGate {
  /** Asks for the lease (now, and again until held; renewed while held). */
  want(kind: LeaseKind, id: string): void;
  /** No longer wanted: released if held. */
  drop(kind: LeaseKind, id: string): void;
  holds(kind: LeaseKind, id: string): boolean;
}
