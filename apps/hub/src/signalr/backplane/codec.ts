// What crosses processes on the backplane's channels: one MessagePack array per message, holding
// the invocation in a protocol-neutral form (method and arguments, not the bytes of a hub protocol),
// so each receiving process builds one Outbound and serializes it once per hub protocol it speaks.
//
//   Send    [1, origin, targetKind, names | nil, except | nil, method, args, coalesceKey | nil]
//   Group   [2, origin, requestId, connectionId, group, add]
//   Ack     [3, requestId, found]
//   Invoke  [4, origin, requestId, connectionId, method, args, timeoutMs]
//   Result  [5, requestId, error | nil, hasResult, result]
//
// `origin` is the sending process's server id (its return channel); targetKind 0 all, 1 groups,
// 2 connections, 3 users. Arguments cross as MessagePack: JSON-like values (objects, arrays,
// strings, numbers, booleans, null) arrive unchanged; `undefined` becomes null, a Date stays a Date,
// a Map becomes an object, bytes become a Uint8Array, and a class instance becomes a plain object of
// its own fields (its toJSON is not called).
import { Decoder, Encoder } from '@msgpack/msgpack';
import type { Target } from './types';

const encoder = new Encoder({ ignoreUndefined: false });
const decoder = new Decoder();

export const Kind = { Send: 1, Group: 2, Ack: 3, Invoke: 4, Result: 5 } as const;

const TARGET_KINDS = ['all', 'groups', 'connections', 'users'] as const;

export type WireMessage =
  | { kind: typeof Kind.Send; origin: string; target: Target; method: string; args: unknown[]; coalesceKey: string | undefined }
  | { kind: typeof Kind.Group; origin: string; requestId: number; connectionId: string; group: string; add: boolean }
  | { kind: typeof Kind.Ack; requestId: number; found: boolean }
  | { kind: typeof Kind.Invoke; origin: string; requestId: number; connectionId: string; method: string; args: unknown[]; timeoutMs: number }
  | { kind: typeof Kind.Result; requestId: number; error: string | undefined; hasResult: boolean; result: unknown };

function bytes(value: unknown[]): Buffer {
  const u = encoder.encode(value);
  return Buffer.from(u.buffer, u.byteOffset, u.byteLength);
}

export function encodeSend(origin: string, target: Target, method: string, args: readonly unknown[], coalesceKey: string | undefined): Buffer {
  const kind = TARGET_KINDS.indexOf(target.kind);
  const names = target.kind === 'groups' ? target.names : target.kind === 'all' ? null : target.ids;
  const except = target.kind === 'all' || target.kind === 'groups' ? (target.except && target.except.size > 0 ? [...target.except] : null) : null;
  return bytes([Kind.Send, origin, kind, names, except, method, args, coalesceKey ?? null]);
}

export function encodeGroup(origin: string, requestId: number, connectionId: string, group: string, add: boolean): Buffer {
  return bytes([Kind.Group, origin, requestId, connectionId, group, add]);
}

export function encodeAck(requestId: number, found: boolean): Buffer {
  return bytes([Kind.Ack, requestId, found]);
}

export function encodeInvoke(origin: string, requestId: number, connectionId: string, method: string, args: readonly unknown[], timeoutMs: number): Buffer {
  return bytes([Kind.Invoke, origin, requestId, connectionId, method, args, timeoutMs]);
}

export function encodeResult(requestId: number, error: string | undefined, hasResult: boolean, result: unknown): Buffer {
  return bytes([Kind.Result, requestId, error ?? null, hasResult, hasResult ? result : null]);
}

function str(v: unknown, field: string): string {
  if (typeof v !== 'string') throw new Error(`backplane message: '${field}' must be a string`);
  return v;
}

function int(v: unknown, field: string): number {
  if (typeof v !== 'number' || !Number.isInteger(v)) throw new Error(`backplane message: '${field}' must be an integer`);
  return v;
}

function positiveNumber(v: unknown, field: string): number {
  if (typeof v !== 'number' || !(v > 0)) throw new Error(`backplane message: '${field}' must be a positive number`);
  return v;
}

function strings(v: unknown, field: string): string[] {
  if (!Array.isArray(v) || !v.every((x) => typeof x === 'string')) throw new Error(`backplane message: '${field}' must be an array of strings`);
  return v as string[];
}

function array(v: unknown, field: string): unknown[] {
  if (!Array.isArray(v)) throw new Error(`backplane message: '${field}' must be an array`);
  return v;
}

function target(kind: unknown, names: unknown, except: unknown): Target {
  const ex = except === null || except === undefined ? undefined : new Set(strings(except, 'except'));
  switch (kind) {
    case 0:
      return ex ? { kind: 'all', except: ex } : { kind: 'all' };
    case 1:
      return ex ? { kind: 'groups', names: strings(names, 'names'), except: ex } : { kind: 'groups', names: strings(names, 'names') };
    case 2:
      return { kind: 'connections', ids: strings(names, 'names') };
    case 3:
      return { kind: 'users', ids: strings(names, 'names') };
    default:
      throw new Error(`backplane message: unknown target kind ${String(kind)}`);
  }
}

/** Throws on anything that is not a backplane message (the caller counts and logs it). */
export function decode(buf: Uint8Array): WireMessage {
  const a = decoder.decode(buf);
  if (!Array.isArray(a)) throw new Error('backplane message: not an array');
  switch (a[0]) {
    case Kind.Send:
      return {
        kind: Kind.Send,
        origin: str(a[1], 'origin'),
        target: target(a[2], a[3], a[4]),
        method: str(a[5], 'method'),
        args: array(a[6], 'args'),
        coalesceKey: a[7] === null || a[7] === undefined ? undefined : str(a[7], 'coalesceKey'),
      };
    case Kind.Group:
      return { kind: Kind.Group, origin: str(a[1], 'origin'), requestId: int(a[2], 'requestId'), connectionId: str(a[3], 'connectionId'), group: str(a[4], 'group'), add: a[5] === true };
    case Kind.Ack:
      return { kind: Kind.Ack, requestId: int(a[1], 'requestId'), found: a[2] === true };
    case Kind.Invoke:
      return {
        kind: Kind.Invoke,
        origin: str(a[1], 'origin'),
        requestId: int(a[2], 'requestId'),
        connectionId: str(a[3], 'connectionId'),
        method: str(a[4], 'method'),
        args: array(a[5], 'args'),
        timeoutMs: positiveNumber(a[6], 'timeoutMs'),
      };
    case Kind.Result:
      return {
        kind: Kind.Result,
        requestId: int(a[1], 'requestId'),
        error: a[2] === null || a[2] === undefined ? undefined : str(a[2], 'error'),
        hasResult: a[3] === true,
        result: a[4],
      };
    default:
      throw new Error(`backplane message: unknown kind ${String(a[0])}`);
  }
}
