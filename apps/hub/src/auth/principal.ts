import { isRole, type Role } from '@cam/protocol';
import type { HubCallerContext } from '../signalr/types';

// Who a connection is. Every connection of a hub mapped with the auth hook has one: from its token,
// or anonymous with the configured anonymous roles. Hub methods read it with principalOf(ctx).

export interface Principal {
  readonly sub: string;
  readonly roles: readonly Role[];
  readonly anonymous: boolean;
}

/** The subject of every anonymous connection. */
export const ANONYMOUS_SUB = 'anonymous';

export function anonymousPrincipal(roles: readonly Role[]): Principal {
  return Object.freeze({ sub: ANONYMOUS_SUB, roles: Object.freeze([...roles]), anonymous: true });
}

export function isPrincipal(value: unknown): value is Principal {
  if (typeof value !== 'object' || value === null) return false;
  const v = value as Partial<Record<keyof Principal, unknown>>;
  return typeof v.sub === 'string' && v.sub !== '' && typeof v.anonymous === 'boolean' && Array.isArray(v.roles) && v.roles.every(isRole);
}

/**
 * The principal stored on a connection: the authenticate hook's result, either as it is or wrapped
 * by a hub that keeps its own per-connection info beside it (the CAM hub stores `{ ...info, user }`).
 */
export function principalFromUser(user: unknown): Principal | undefined {
  if (isPrincipal(user)) return user;
  if (typeof user === 'object' && user !== null && 'user' in user && isPrincipal(user.user)) return user.user;
  return undefined;
}

/** The caller's principal; throws when the hub was mapped without the auth hook (a wiring error). */
export function principalOf(ctx: Pick<HubCallerContext, 'user' | 'connectionId'>): Principal {
  const p = principalFromUser(ctx.user);
  if (!p) throw new Error(`connection ${ctx.connectionId} has no principal: the hub was mapped without the auth hook`);
  return p;
}

export function hasRole(p: Principal, role: Role): boolean {
  return p.roles.includes(role);
}

/** The same identity at negotiate and at transport connect: the subject and anonymity must not change. */
export function samePrincipal(a: unknown, b: unknown): boolean {
  const pa = principalFromUser(a);
  const pb = principalFromUser(b);
  if (!pa || !pb) return pa === pb;
  return pa.sub === pb.sub && pa.anonymous === pb.anonymous;
}
