import { AgentState } from './agents';
import { FlightMode, MAX_ALTITUDE_M, MAX_HORIZONTAL_M, MAX_SPEED_MPS, MIN_ALTITUDE_M } from './primitives';

// States are the bulk of the traffic (thousands per second through the hub), and a full schema
// parse costs several microseconds each. This check accepts only plainly valid states, without
// copying; whatever it does not accept goes through the schema, which either refuses it with a
// named field or strips it. So the check may be stricter than the schema, never looser (a test
// holds the two together).

const MODES: ReadonlySet<unknown> = new Set(FlightMode.options);
const KNOWN_KEYS: readonly string[] = Object.keys(AgentState.shape);

/** The characters of an Id (the schema's /^[A-Za-z0-9._:@-]+$/), by char code: a table, not a regex call per state. */
const ID_CHAR = new Uint8Array(128);
for (const c of 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._:@-') ID_CHAR[c.charCodeAt(0)] = 1;

function isId(v: unknown): boolean {
  if (typeof v !== 'string' || v.length === 0 || v.length > 128) return false;
  for (let i = 0; i < v.length; i++) {
    const c = v.charCodeAt(i);
    if (c >= 128 || ID_CHAR[c] === 0) return false;
  }
  return true;
}

/** A key of AgentState: compared with each, as few as they are (a Set lookup costs more). */
function isKnownKey(key: string): boolean {
  for (let i = 0; i < KNOWN_KEYS.length; i++) if (KNOWN_KEYS[i] === key) return true;
  return false;
}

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
  if (!isId(s.id)) return false;
  if (!isCount(s.seq)) return false;
  const t = s.t;
  if (typeof t !== 'number' || !Number.isFinite(t) || t < 0) return false;
  if (!isPosition(s.position) || !isVelocity(s.velocity) || !isVec3(s.attitude)) return false;
  if (!MODES.has(s.mode)) return false;
  if (s.epoch !== undefined && !isCount(s.epoch)) return false;
  let keys = 0;
  for (const key in s) {
    if (!isKnownKey(key)) return false;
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
