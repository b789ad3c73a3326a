import type { AgentSnapshot } from '@cam/protocol';
export { snapshotAge } from '@cam/client';
import { AgentHost, type WindSpec } from '@cam/sim';

// A hand-over takes time (the owner's last state is some way in the past when a worker gets it), and
// everyone else's view of the agent went on moving meanwhile. So the adopter first flies the agent
// alone, under its active command, for as long as the state is old, and takes over from there.

/** Longest catch-up, s: an agent held longer than this by the hub goes on from where it stopped. */
export const MAX_CATCH_UP_S = 30;

export interface CaughtUp {
  /** The snapshot advanced by `ageSeconds` (same announcement; state and command as flown). */
  snapshot: AgentSnapshot;
  /** How far it was flown, s (whole time steps, at most the cap). */
  flownSeconds: number;
}

/** The adopter's air: the world's wind, and the adopter's tick now (the catch-up ends there, so gusts line up). */
export interface CatchUpAir {
  wind?: WindSpec;
  nowTick?: number;
}

/** Flies the agent of `snapshot` for `ageSeconds` (capped at `maxSeconds`) on a step of `dt`, in the world's wind. */
export function catchUp(snapshot: AgentSnapshot, ageSeconds: number, dt: number, maxSeconds = MAX_CATCH_UP_S, air: CatchUpAir = {}): CaughtUp {
  const id = snapshot.announcement.id;
  const seconds = Math.min(Math.max(0, ageSeconds), maxSeconds);
  const ticks = Math.floor(seconds / dt + 1e-9);
  if (ticks === 0) return { snapshot, flownSeconds: 0 };
  const startTick = Math.max(0, (air.nowTick ?? 0) - ticks);
  const scratch = new AgentHost({ dt, maxElapsed: ticks * dt + 1, startTick, ...(air.wind ? { wind: air.wind } : {}) });
  scratch.adopt(snapshot);
  for (let i = 0; i < ticks; i++) scratch.step();
  const flown = scratch.snapshot(id)!;
  const out: AgentSnapshot = { announcement: snapshot.announcement, state: flown.state };
  if (flown.command) out.command = flown.command;
  if (snapshot.receivedAt !== undefined) out.receivedAt = snapshot.receivedAt;
  return { snapshot: out, flownSeconds: ticks * dt };
}
