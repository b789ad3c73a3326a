// One fuzzed call of the CAM hub: a method of HUB_METHODS (or an unknown one) with arguments built
// from its schema, then mutated (wrong types, missing and extra fields, huge strings and arrays,
// NaN, Infinity and 1e300, deep nesting, wrong argument counts), sent as an invocation that waits
// for its Completion, a non-blocking send, or a stream invocation.
import { HUB_METHOD_NAMES, HUB_METHODS, PROTOCOL_VERSION, type HubMethodName } from '@cam/protocol';
import { int, pick, validValue, type IdSource, type Rand } from './schema-values';

export type CallKind = 'invoke' | 'send' | 'stream';

export interface FuzzCall {
  kind: CallKind;
  target: string;
  args: unknown[];
  /** What was done to the arguments, for the report and for a failing seed's message. */
  mutation: string;
  /** True when the call is known to be refused: an unknown method, a wrong count, a value its schema refuses. */
  invalid: boolean;
}

/** What a connection believes about itself, so that valid calls are often accepted ones too. */
export interface CallContext {
  ownerId: string;
  ownerKind: string;
  helloSent: boolean;
}

// (method names match case-insensitively, as in ASP.NET Core SignalR: 'hello' is Hello, not unknown)
const UNKNOWN_METHODS = ['Nope', 'Time ', '', 'constructor', '__proto__', 'toString', 'Hello\u0000', 'x'.repeat(300)];
const ODD_NUMBERS = [Number.NaN, Infinity, -Infinity, 1e300, -1e300, -0, 2 ** 53 + 2, 1.5, -1, 4_294_967_296];
const ODD_VALUES: unknown[] = [null, true, false, 0, '', 'x', [], {}, [[]], { a: 1 }, '\ud800', 'null', -1];

/** A value of the wrong type for anything: one of the odd values or odd numbers. */
function oddValue(r: Rand): unknown {
  return r() < 0.5 ? pick(r, ODD_NUMBERS) : pick(r, ODD_VALUES);
}

function nested(r: Rand, depth: number): unknown {
  let v: unknown = pick(r, [1, 'deep', null]);
  for (let i = 0; i < depth; i++) v = r() < 0.5 ? [v] : { d: v };
  return v;
}

/** Paths to every value inside `v` (objects and arrays), the root included. */
function paths(v: unknown, prefix: (string | number)[] = [], out: (string | number)[][] = [], limit = 200): (string | number)[][] {
  if (out.length >= limit) return out;
  out.push(prefix);
  if (Array.isArray(v)) v.forEach((x, i) => paths(x, [...prefix, i], out, limit));
  else if (v !== null && typeof v === 'object') for (const [k, x] of Object.entries(v)) paths(x, [...prefix, k], out, limit);
  return out;
}

function setAt(root: unknown, path: (string | number)[], value: unknown | typeof DELETE): unknown {
  if (path.length === 0) return value === DELETE ? undefined : value;
  let parent = root as Record<string | number, unknown>;
  for (const key of path.slice(0, -1)) parent = parent[key] as Record<string | number, unknown>;
  const last = path[path.length - 1];
  if (value === DELETE) {
    if (Array.isArray(parent)) parent.splice(Number(last), 1);
    else delete parent[last];
  } else parent[last] = value;
  return root;
}
const DELETE = Symbol('delete');

/** Mutates a copy of `value` in one of several ways; returns the copy and what was done. */
export function mutate(r: Rand, value: unknown): { value: unknown; mutation: string } {
  const copy = structuredClone(value);
  const all = paths(copy);
  const path = pick(r, all);
  const where = path.join('.') || '(root)';
  switch (int(r, 0, 8)) {
    case 0:
      return { value: setAt(copy, path, oddValue(r)), mutation: `wrong type at ${where}` };
    case 1:
      return path.length ? { value: setAt(copy, path, DELETE), mutation: `missing ${where}` } : { value: undefined, mutation: 'missing argument' };
    case 2: {
      const objects = all.filter((p) => { const v = p.reduce<unknown>((o, k) => (o as Record<string | number, unknown>)[k], copy); return v !== null && typeof v === 'object' && !Array.isArray(v); });
      if (objects.length === 0) return { value: setAt(copy, path, oddValue(r)), mutation: `wrong type at ${where}` };
      const at = pick(r, objects);
      const target = at.reduce<unknown>((o, k) => (o as Record<string | number, unknown>)[k], copy) as Record<string, unknown>;
      target[pick(r, ['extra', 'constructor', 'x'.repeat(200)])] = oddValue(r);
      return { value: copy, mutation: `extra field at ${at.join('.') || '(root)'}` };
    }
    case 3:
      return { value: setAt(copy, path, 'x'.repeat(pick(r, [1_000, 20_000, 200_000]))), mutation: `huge string at ${where}` };
    case 4:
      return { value: setAt(copy, path, Array.from({ length: pick(r, [1_000, 6_000, 12_000]) }, (_, i) => (r() < 0.5 ? i : `id-${i}`))), mutation: `huge array at ${where}` };
    case 5:
      return { value: setAt(copy, path, pick(r, ODD_NUMBERS)), mutation: `odd number at ${where}` };
    case 6: {
      // within any sensible nesting limit most of the time; past 64 levels now and then
      const depth = r() < 0.85 ? int(r, 8, 40) : int(r, 65, 300);
      return { value: setAt(copy, path, nested(r, depth)), mutation: `nested ${depth} deep at ${where}` };
    }
    case 7: {
      // a valid value of the right shape with one number replaced by an out-of-range one
      const numbers = all.filter((p) => typeof p.reduce<unknown>((o, k) => (o as Record<string | number, unknown>)[k], copy) === 'number');
      const at = numbers.length ? pick(r, numbers) : path;
      return { value: setAt(copy, at, pick(r, [1e300, -1e300, 1e9, -1e9, Number.MAX_VALUE])), mutation: `out of range at ${at.join('.') || '(root)'}` };
    }
    default:
      return { value: setAt(copy, path, null), mutation: `null at ${where}` };
  }
}

/**
 * The hub reads a field whose value is null as an absent one (MessagePack, .NET and Python clients
 * send absent optional fields so); the local check of validity does the same.
 */
function withoutNullFields(value: unknown): unknown {
  if (Array.isArray(value)) value.forEach(withoutNullFields);
  else if (value !== null && typeof value === 'object') {
    const record = value as Record<string, unknown>;
    for (const key of Object.keys(record)) {
      if (record[key] === null) delete record[key];
      else withoutNullFields(record[key]);
    }
  }
  return value;
}

/** Whether the hub must refuse these arguments (as they arrive, after the wire's encoding) for `method`. */
export function refused(method: string, args: unknown[]): boolean {
  if (!Object.hasOwn(HUB_METHODS, method)) return true;
  const schema = HUB_METHODS[method as HubMethodName].argument?.schema;
  if (!schema) return args.length !== 0;
  return args.length !== 1 || !schema.safeParse(withoutNullFields(structuredClone(args[0]))).success;
}

/** Makes a generated argument fit the connection, so that valid calls reach past the ownership checks. */
function fit(method: HubMethodName, value: unknown, ctx: CallContext, r: Rand): unknown {
  const v = value as Record<string, unknown>;
  if (r() < 0.2) return value;
  if (method === 'Hello') {
    v.protocolVersion = r() < 0.9 ? PROTOCOL_VERSION : v.protocolVersion;
    v.ownerId = ctx.ownerId;
    v.ownerKind = r() < 0.85 ? ctx.ownerKind : v.ownerKind;
  } else if (method === 'Announce') {
    v.ownerId = ctx.ownerId;
    v.ownerKind = ctx.ownerKind;
    (v.state as Record<string, unknown>).id = v.id;
  }
  return value;
}

export interface FrameChoice {
  /** The methods fuzzed; every one of HUB_METHODS by default. */
  methods?: readonly HubMethodName[];
}

/** One call: which method, how it is sent, its arguments and how they were spoiled. */
export function fuzzCall(r: Rand, ids: IdSource, ctx: CallContext, choice: FrameChoice = {}): FuzzCall {
  const kind: CallKind = r() < 0.85 ? 'invoke' : r() < 0.75 ? 'send' : 'stream';
  if (r() < 0.04) return { kind, target: pick(r, UNKNOWN_METHODS), args: r() < 0.5 ? [] : [oddValue(r)], mutation: 'unknown method', invalid: true };
  // A connection that has not said Hello says it first most of the time.
  const methods = choice.methods ?? HUB_METHOD_NAMES;
  const method: HubMethodName = !ctx.helloSent && r() < 0.6 && methods.includes('Hello') ? 'Hello' : pick(r, methods);
  const spec = HUB_METHODS[method];
  const schema = spec.argument?.schema;
  let args: unknown[] = schema ? [fit(method, validValue(schema, r, ids), ctx, r)] : [];
  let mutation = 'none';
  const roll = r();
  if (roll < 0.4) {
    const m = mutate(r, args.length ? args[0] : {});
    args = args.length || m.value !== undefined ? [m.value] : [];
    mutation = m.mutation;
  } else if (roll < 0.5) {
    const n = pick(r, [0, 2, 3, 20]);
    args = n === 0 ? [] : Array.from({ length: n }, (_, i) => args[0] ?? oddValue(r) ?? i);
    mutation = `${n} arguments`;
  }
  return { kind, target: method, args, mutation, invalid: refused(method, args) };
}
