import type { AgentSnapshot, AgentState, Command, ConvoyPlan, FlightMode, VehicleType, WindSpec } from '@cam/protocol';

// Messages between the main thread and the simulation worker.

export interface SpawnSpec {
  id: string;
  type: VehicleType;
  position: [number, number, number];
  yaw?: number;
  mode?: FlightMode;
}

export type ToWorker =
  | { kind: 'spawn'; req: number; spec: SpawnSpec }
  | { kind: 'adopt'; req: number; snapshot: AgentSnapshot }
  | { kind: 'remove'; id: string }
  | { kind: 'command'; req: number; id: string; command: Command }
  | { kind: 'epoch'; id: string; epoch: number }
  | { kind: 'convoy'; plan: ConvoyPlan }
  | { kind: 'forget'; id: string }
  | { kind: 'observe'; states: AgentState[] }
  /** The world's wind (and the tick its gusts are at now): the host flies in it from then on. */
  | { kind: 'wind'; wind?: WindSpec; startTick?: number };

/** Floats per agent in a frame: position (3), velocity (3), attitude (3), sim time (1). */
export const FRAME_STRIDE = 10;

export type FromWorker =
  | { kind: 'ready' }
  /** Something the worker could not do outside a request (a bad convoy plan, say). */
  | { kind: 'warning'; message: string }
  | { kind: 'reply'; req: number; state?: AgentState; error?: string }
  /** States due for publishing to the hub (at the host's publish rate). */
  | { kind: 'publish'; states: AgentState[] }
  /**
   * Every own agent's pose for drawing, packed. `ids` and `modes` come only when they changed
   * since the previous frame (`layout` counts the changes); otherwise the last ones still hold.
   */
  | { kind: 'frame'; layout: number; ids?: string[]; modes: Uint8Array; data: Float64Array };

export const MODES: readonly FlightMode[] = ['landed', 'takeoff', 'hold', 'waypoint', 'velocity', 'attitude', 'land', 'convoy'];
