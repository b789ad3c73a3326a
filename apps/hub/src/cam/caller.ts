import { ROLES, type Role } from '@cam/protocol';
import { principalFromUser, type Principal } from '../auth/principal';
import type { HubCallerContext } from '../signalr/types';

// The caller's principal as the CAM hub sees it. startHub always maps the hub with the auth hook, so
// every connection has one. A hub mounted without any authenticate hook serves in-process callers
// only (unit tests over memory links): it is told so (`trustUnauthenticated`) and grants them every
// role; otherwise a connection without a principal has no role at all.

const IN_PROCESS: Principal = Object.freeze({ sub: 'in-process', roles: Object.freeze([...ROLES]) as readonly Role[], anonymous: true });
const NOBODY: Principal = Object.freeze({ sub: 'anonymous', roles: Object.freeze([]) as readonly Role[], anonymous: true });

export function callerPrincipal(context: Pick<HubCallerContext, 'user'>, trustUnauthenticated: boolean): Principal {
  return principalFromUser(context.user) ?? (trustUnauthenticated ? IN_PROCESS : NOBODY);
}

/** The subject an owner record is bound to: authenticated principals only. */
export function boundSubject(principal: Principal): string | undefined {
  return principal.anonymous ? undefined : principal.sub;
}
