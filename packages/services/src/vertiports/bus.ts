import type { AgentCommand, AgentState, GeoPoint, Vertiport, VertiportSlot, VertiportSlotRequest } from '@cam/protocol';

// What the vertiport service and the taxi fleet need from the world, in one process (the headless runner's
// queue) or over the hub: a clock (seconds), agents' states and a way to publish. Message times are hub
// times: milliseconds of that clock.

export interface VertiportBus {
  readonly ownerId: string;
  readonly origin: GeoPoint;
  now(): number;
  state(id: string): AgentState | undefined;
  publishVertiport(vertiport: Vertiport): void;
  publishVertiportSlot(slot: VertiportSlot): void;
  warn(message: string): void;
}

export interface FleetBus {
  readonly ownerId: string;
  readonly origin: GeoPoint;
  now(): number;
  state(id: string): AgentState | undefined;
  sendCommand(command: AgentCommand): void;
  requestVertiportSlot(request: VertiportSlotRequest): void;
  warn(message: string): void;
}

export const toHubMs = (seconds: number): number => Math.max(0, Math.round(seconds * 1000));
