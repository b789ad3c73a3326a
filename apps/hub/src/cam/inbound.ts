import {
  AgentState,
  AgentStateBatch,
  HUB_METHODS,
  HUB_METHOD_NAMES,
  PROTOCOL_VERSION,
  isPlainAgentState,
  isPlainAgentStateList,
  validate,
  type HubMethodArg,
  type HubMethodName,
  type HubMethodResult,
  type HubMethods,
  type Role,
} from '@cam/protocol';
import type { z } from 'zod';
import type { HubInvocationContext, HubMethod } from '../signalr/types';
import { withReceipt, type PreEncoded, type ReceiptedResult, type Settled } from '../signalr/pre-encoded';
import { CamError } from './errors';
import { checkMethod } from './permissions';
import { peekSession, requireSession, type Session } from './session';

// Checks every inbound argument against its schema before anything else looks at it, and turns a
// table of handlers, one per name of HUB_METHODS, into the SignalR hub's methods: the schema comes
// from the map, so a handler's argument type is inferred and cannot be checked with the wrong schema.

/**
 * Absent optional fields arrive as null from several clients (MessagePack encoders, .NET, Python);
 * the schemas say "absent", so null-valued keys are dropped. Mutates the freshly decoded value.
 */
export function dropNulls(value: unknown): unknown {
  if (Array.isArray(value)) {
    for (const item of value) if (item !== null && typeof item === 'object') dropNulls(item);
  } else if (value !== null && typeof value === 'object') {
    const record = value as Record<string, unknown>;
    for (const key in record) {
      const item = record[key];
      if (item === null) delete record[key];
      else if (typeof item === 'object') dropNulls(item);
    }
  }
  return value;
}

/** The parsed value, or a CamError `<name>: <field path>: <problem>`. */
export function parse<S extends z.ZodType>(name: string, schema: S, value: unknown): z.infer<S> {
  const result = validate(name, schema, dropNulls(value));
  if (!result.ok) throw new CamError('invalid', result.error);
  return result.value;
}

/** A state: plain valid ones pass without a copy; anything else goes through the schema. */
export function parseState(value: unknown): AgentState {
  return isPlainAgentState(value) ? value : parse('AgentState', AgentState, value);
}

/** A batch of states, the hot path: same fast check per state, schema on anything unusual. */
export function parseStateBatch(value: unknown): AgentStateBatch {
  if (typeof value === 'object' && value !== null) {
    const batch = value as Record<string, unknown>;
    let keys = 0;
    for (const _ in batch) keys++;
    if (keys === 1 && isPlainAgentStateList(batch.states)) return batch as AgentStateBatch;
  }
  return parse('AgentStateBatch', AgentStateBatch, value);
}

export function versionMismatch(got: unknown): string {
  return `Hello: protocolVersion: this hub speaks CAM protocol version ${PROTOCOL_VERSION}, the client sent ${String(got)}; use a client of the same protocol version`;
}

/** Hello: another protocol version is refused as such before its content is checked (it may differ). */
function parseHello(value: unknown): HubMethodArg<'Hello'> {
  const version = (value as { protocolVersion?: unknown } | null)?.protocolVersion;
  if (typeof version === 'number' && version !== PROTOCOL_VERSION) {
    throw new CamError('protocol-version', versionMismatch(version));
  }
  return parse(HUB_METHODS.Hello.argument.name, HUB_METHODS.Hello.argument.schema, value);
}

/** Methods whose argument is read by something faster or stricter than the plain schema check. */
const PARSERS: { readonly [M in HubMethodName]?: (value: unknown) => HubMethodArg<M> } = {
  Hello: parseHello,
  PublishState: parseState,
  PublishStates: parseStateBatch,
};

/** The argument of `method`, checked against the schema HUB_METHODS gives it (or a refusal). */
export function parseArgument<M extends HubMethodName>(method: M, value: unknown): HubMethodArg<M> {
  const parser = PARSERS[method] as ((value: unknown) => HubMethodArg<M>) | undefined;
  if (parser) return parser(value);
  const argument = HUB_METHODS[method].argument as HubMethods[HubMethodName]['argument'];
  if (argument === null) return undefined as HubMethodArg<M>;
  return parse(argument.name, argument.schema, value) as HubMethodArg<M>;
}

/** One call of a CAM hub method: the SignalR invocation and who the caller is (Hello is the only method without a session). */
export interface CamCall<M extends HubMethodName> {
  readonly invocation: HubInvocationContext;
  readonly session: M extends 'Hello' ? Session | undefined : Session;
}

/** The handler's parameters after the call: the parsed argument, or nothing for a method without one. */
export type CamHandlerArgs<M extends HubMethodName> = HubMethods[M]['argument'] extends null ? [] : [argument: HubMethodArg<M>];

/** A PreEncoded that decodes to a T (`decodesTo` only carries the type). */
export type EncodedAs<T> = PreEncoded & { readonly decodesTo?: T };

/** A result sent with a receipt (signalr/pre-encoded.ts), typed by what the client decodes. */
export type Receipted<T> = ReceiptedResult & { readonly result: T | EncodedAs<T> };

export function receipted<T>(result: T | EncodedAs<T>, settled: Settled): Receipted<T> {
  return withReceipt(result, settled) as Receipted<T>;
}

export type CamHandler<M extends HubMethodName> = (
  call: CamCall<M>,
  ...args: CamHandlerArgs<M>
) => Promise<HubMethodResult<M> | Receipted<HubMethodResult<M>>>;

/** A handler for every hub method: a missing or misspelt name does not compile. */
export type CamHandlers = { readonly [M in HubMethodName]: CamHandler<M> };

export interface BindOptions {
  /** Every refusal (a CamError, or anything a handler threw) of every method, before it reaches the caller. */
  refused(method: HubMethodName, error: unknown, invocation: HubInvocationContext): void;
  /** The caller's roles, checked against the permission table before the argument is even parsed. */
  roles(invocation: HubInvocationContext): readonly Role[];
}

/**
 * The SignalR methods of the CAM hub: each checks the session (every method but Hello needs one)
 * and the caller's roles against the permission table (permissions.ts), parses its argument with the schema of HUB_METHODS, then runs its handler. Each function declares
 * exactly the parameters of the map (the SignalR layer checks the argument count against them).
 */
export function bindHubMethods(handlers: CamHandlers, options: BindOptions): Record<HubMethodName, HubMethod> {
  const methods = {} as Record<HubMethodName, HubMethod>;
  for (const name of HUB_METHOD_NAMES) {
    const handler = handlers[name] as (call: CamCall<HubMethodName>, argument?: unknown) => Promise<unknown>;
    async function run(invocation: HubInvocationContext, raw: unknown): Promise<unknown> {
      try {
        const session = name === 'Hello' ? peekSession(invocation.context) : requireSession(invocation.context, name);
        checkMethod(name, options.roles(invocation));
        const call = { invocation, session } as CamCall<HubMethodName>;
        if (HUB_METHODS[name].argument === null) return await handler(call);
        return await handler(call, parseArgument(name, raw));
      } catch (error) {
        options.refused(name, error, invocation);
        throw error;
      }
    }
    methods[name] =
      HUB_METHODS[name].argument === null
        ? function (this: HubInvocationContext) {
            return run(this, undefined);
          }
        : function (this: HubInvocationContext, argument: unknown) {
            return run(this, argument);
          };
  }
  return methods;
}
