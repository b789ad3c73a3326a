import type { AgentState, ConvoyPlan, NoFlyZone, SarOperation } from '@cam/protocol';
import { lerpAngle } from '../interpolation';
import type { AgentTrack, WorldMessage } from './recording';

// What a recording says at time t: each agent's state is the latest at or before t, interpolated
// towards the next one as the live view interpolates between bracketing states; the world is the
// latest version of each zone, operation and convoy plan at or before t.

/** Index of the last time <= t, or -1. */
export function indexAt(times: readonly number[], t: number): number {
  let lo = 0;
  let hi = times.length - 1;
  if (hi < 0 || times[0] > t) return -1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}

/** The agent's state at t, or undefined before its first state or after its removal. */
export function stateAt(track: AgentTrack, t: number): AgentState | undefined {
  if (track.removedAt !== undefined && t >= track.removedAt) return undefined;
  const i = indexAt(track.times, t);
  if (i < 0) return undefined;
  const s0 = track.states[i];
  const s1 = track.states[i + 1];
  if (!s1) return s0;
  const t0 = track.times[i];
  const t1 = track.times[i + 1];
  const f = t1 > t0 ? (t - t0) / (t1 - t0) : 0;
  if (f <= 0) return s0;
  const lerp = (a: readonly number[], b: readonly number[]): [number, number, number] => [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f];
  return {
    ...s0,
    t: s0.t + (s1.t - s0.t) * f,
    position: lerp(s0.position, s1.position),
    velocity: lerp(s0.velocity, s1.velocity),
    attitude: [lerpAngle(s0.attitude[0], s1.attitude[0], f), lerpAngle(s0.attitude[1], s1.attitude[1], f), lerpAngle(s0.attitude[2], s1.attitude[2], f)],
  };
}

export interface WorldAt {
  zones: Map<string, NoFlyZone>;
  operations: Map<string, SarOperation>;
  convoys: Map<string, ConvoyPlan>;
  /** Each agent's latest command (SAR units' search tracks). */
  commands: Map<string, WorldMessage & { topic: 'AgentCommand' }>;
}

/** The world after the first `count` messages (those at or before t: count = indexAt(times, t) + 1). */
export function worldAt(messages: readonly WorldMessage[], count: number): WorldAt {
  const w: WorldAt = { zones: new Map(), operations: new Map(), convoys: new Map(), commands: new Map() };
  for (let i = 0; i < count && i < messages.length; i++) {
    const m = messages[i];
    if (m.topic === 'NoFlyZone') w.zones.set(m.value.id, m.value);
    else if (m.topic === 'SarOperation') w.operations.set(m.value.id, m.value);
    else if (m.topic === 'ConvoyPlan') w.convoys.set(m.value.id, m.value);
    else w.commands.set(m.value.agentId, m);
  }
  return w;
}
