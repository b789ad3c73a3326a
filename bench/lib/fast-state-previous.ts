// The per-state check of packages/protocol/src/fast-state.ts as it was before the MessagePack
// decoding work, kept as the baseline of bench/msgpack-decode.ts (not used by the hub).
import { AgentState, FlightMode, MAX_ALTITUDE_M, MAX_HORIZONTAL_M, MAX_SPEED_MPS, MIN_ALTITUDE_M } from '@cam/protocol';

// States are the bulk of the traffic (thousands per second through the hub), and a full schema
// parse costs several microseconds each. This check accepts only plainly valid states, without
// copying; whatever it does not accept goes through the schema, which either refuses it with a
// named field or strips it. So the check may be stricter than the schema, never looser (a test
// holds the two together).

const ID = /^[A-Za-z0-9._:@-]+$/;
const MODES: ReadonlySet<unknown> = new Set(FlightMode.options);
const KNOWN_KEYS: ReadonlySet<string> = new Set(Object.keys(AgentState.shape));

function isVec3(v: unknown): boolean {
  return (
    Array.isArray(v) &&
    v.length === 3 &&
    typeof v[0] === 'number' &&
    Number.isFinite(v[0]) &&
    typeof v[1] === 'number' &&
    Number.isFinite(v[1]) &&
    typeof v[2] === 'number' &&
    Number.isFinite(v[2])
  );
}

/** A finite number within lo..hi (NaN and infinities fail every comparison). */
function within(v: unknown, lo: number, hi: number): boolean {
  return typeof v === 'number' && v >= lo && v <= hi;
}

function isPosition(v: unknown): boolean {
  return (
    Array.isArray(v) &&
    v.length === 3 &&
    within(v[0], -MAX_HORIZONTAL_M, MAX_HORIZONTAL_M) &&
    within(v[1], -MAX_HORIZONTAL_M, MAX_HORIZONTAL_M) &&
    within(v[2], MIN_ALTITUDE_M, MAX_ALTITUDE_M)
  );
}

function isVelocity(v: unknown): boolean {
  return (
    Array.isArray(v) &&
    v.length === 3 &&
    within(v[0], -MAX_SPEED_MPS, MAX_SPEED_MPS) &&
    within(v[1], -MAX_SPEED_MPS, MAX_SPEED_MPS) &&
    within(v[2], -MAX_SPEED_MPS, MAX_SPEED_MPS)
  );
}

function isCount(v: unknown): boolean {
  return typeof v === 'number' && Number.isSafeInteger(v) && v >= 0;
}

/** True when `value` is an AgentState exactly as the schema would output it (no unknown keys). */
export function isPlainAgentState(value: unknown): value is AgentState {
  if (typeof value !== 'object' || value === null || Array.isArray(value)) return false;
  const s = value as Record<string, unknown>;
  const id = s.id;
  if (typeof id !== 'string' || id.length === 0 || id.length > 128 || !ID.test(id)) return false;
  if (!isCount(s.seq)) return false;
  const t = s.t;
  if (typeof t !== 'number' || !Number.isFinite(t) || t < 0) return false;
  if (!isPosition(s.position) || !isVelocity(s.velocity) || !isVec3(s.attitude)) return false;
  if (!MODES.has(s.mode)) return false;
  if (s.epoch !== undefined && !isCount(s.epoch)) return false;
  let keys = 0;
  for (const key in s) {
    if (!KNOWN_KEYS.has(key)) return false;
    keys++;
  }
  return keys >= 7;
}

/** True when every element is a plain state and the count is within the batch limits (1..5000). */
export function isPlainAgentStateList(states: unknown): states is AgentState[] {
  if (!Array.isArray(states) || states.length === 0 || states.length > 5_000) return false;
  for (let i = 0; i < states.length; i++) if (!isPlainAgentState(states[i])) return false;
  return true;
}
