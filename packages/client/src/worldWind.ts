import type { WindSpec, WorldDescription } from '@cam/protocol';

// The world's wind as an owner's AgentHost takes it. Every owner (tab, worker, live runner) builds
// its host from the world the hub sent, so all of them fly in one field. A gusty field depends on
// time: with the wind's `epoch`, an owner starts its simulation clock at (hub time - epoch), so
// owners that start at different moments read the gusts at the same phase (to within their clock
// offsets to the hub and the drift of their real-time loops).

export interface HostWind {
  wind?: WindSpec;
  startTick?: number;
}

/** `{ wind, startTick }` for `new AgentHost({ dt, ...hostWind(world, hubNowMs, dt) })`; `{}` in still air. */
export function hostWind(world: WorldDescription, hubNowMs: number, dt: number): HostWind {
  const wind = world.wind;
  if (!wind) return {};
  if (wind.epoch === undefined) return { wind };
  return { wind, startTick: Math.max(0, Math.round((hubNowMs - wind.epoch) / 1000 / dt)) };
}
