// Hubs declared as classes or as plain objects, normalised into one shape the dispatcher uses.
import type { CloseReason } from './close';
import type {
  GroupManager,
  HubCallerClients,
  HubCallerContext,
  HubDefinition,
  HubInvocationContext,
  HubMethod,
} from './types';

/**
 * Base class for class-declared hubs. Public prototype methods are the hub methods (names starting
 * with '_' and the lifecycle hooks are not). Each invocation runs with `this` set to an object whose
 * prototype is the hub instance, with `context`, `clients`, `groups` and `signal` for that call, so
 * keep shared state in objects held by the instance (fields assigned during a call stay on that call).
 */
export abstract class Hub implements HubInvocationContext {
  declare readonly context: HubCallerContext;
  declare readonly clients: HubCallerClients;
  declare readonly groups: GroupManager;
  declare readonly signal: AbortSignal;
  onConnected?(): void | Promise<void>;
  /**
   * After the connection ended. `error` is set when the end carries a message (undefined for a clean
   * close); `reason` always says why, as a kind to branch on (see CloseEvents).
   */
  onDisconnected?(error: Error | undefined, reason: CloseReason): void | Promise<void>;
}

export interface ResolvedMethod {
  readonly name: string;
  readonly fn: HubMethod;
  /** Declared parameters (Function.length): invocations must pass exactly this many arguments. */
  readonly arity: number;
}

export interface ResolvedHub {
  find(name: string): ResolvedMethod | undefined;
  /** Builds the `this` of one invocation. */
  bind(ctx: HubInvocationContext): HubInvocationContext;
  onConnected?: (this: HubInvocationContext) => void | Promise<void>;
  onDisconnected?: (this: HubInvocationContext, error: Error | undefined, reason: CloseReason) => void | Promise<void>;
}

const LIFECYCLE = new Set(['constructor', 'onConnected', 'onDisconnected']);

function isHubInstance(hub: Hub | HubDefinition): hub is Hub {
  return hub instanceof Hub;
}

export function resolveHub(hub: Hub | HubDefinition): ResolvedHub {
  const exact = new Map<string, ResolvedMethod>();
  const add = (name: string, fn: HubMethod) => {
    if (!exact.has(name)) exact.set(name, { name, fn, arity: fn.length });
  };
  let bind: (ctx: HubInvocationContext) => HubInvocationContext;
  let onConnected: ResolvedHub['onConnected'];
  let onDisconnected: ResolvedHub['onDisconnected'];

  if (isHubInstance(hub)) {
    // Walk the prototype chain up to Hub itself; subclasses shadow their bases.
    for (let p = Object.getPrototypeOf(hub); p && p !== Hub.prototype; p = Object.getPrototypeOf(p)) {
      for (const name of Object.getOwnPropertyNames(p)) {
        if (LIFECYCLE.has(name) || name.startsWith('_')) continue;
        const d = Object.getOwnPropertyDescriptor(p, name);
        if (d && typeof d.value === 'function') add(name, d.value as HubMethod);
      }
    }
    bind = (ctx) => {
      const self = Object.create(hub) as Record<string, unknown>;
      self.context = ctx.context;
      self.clients = ctx.clients;
      self.groups = ctx.groups;
      self.signal = ctx.signal;
      return self as unknown as HubInvocationContext;
    };
    onConnected = hub.onConnected as ResolvedHub['onConnected'];
    onDisconnected = hub.onDisconnected as ResolvedHub['onDisconnected'];
  } else {
    for (const [name, fn] of Object.entries(hub.methods)) {
      if (typeof fn !== 'function') throw new TypeError(`Hub method '${name}' must be a function.`);
      add(name, fn);
    }
    bind = (ctx) => ctx;
    onConnected = hub.onConnected;
    onDisconnected = hub.onDisconnected;
  }

  // Method names match exactly first, then case-insensitively (as ASP.NET Core hubs do).
  const folded = new Map<string, ResolvedMethod>();
  for (const m of exact.values()) {
    const k = m.name.toLowerCase();
    if (!folded.has(k)) folded.set(k, m);
  }
  return {
    find: (name) => exact.get(name) ?? folded.get(name.toLowerCase()),
    bind,
    onConnected,
    onDisconnected,
  };
}
