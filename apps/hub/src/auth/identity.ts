import type { IncomingMessage } from 'node:http';
import type { Role } from '@cam/protocol';
import { mintToken } from '@cam/services/auth';
import type { HubOptions } from '../signalr/types';
import { createAuthenticate, type Authenticate } from './authenticate';
import type { HubAuthOptions } from './config';
import { isLoopbackHost } from './anonymous';
import { originPolicy, type OriginCheck } from './origins';
import { samePrincipal } from './principal';
import { createVerifier } from './verify';

// Everything the hub process needs from its identity settings, built once: the SignalR hooks, the
// origin check for its plain HTTP routes, and minting with the hub key.

export interface HubIdentity {
  authenticate: Authenticate;
  isOriginAllowed: OriginCheck;
  /** authenticate, sameUser and isOriginAllowed, for every mapped hub. */
  hubOptions: Pick<HubOptions, 'authenticate' | 'sameUser' | 'isOriginAllowed'>;
  /** A token for a program this hub trusts (its embedded worker and services). */
  mint(sub: string, roles: readonly Role[], ttlSeconds: number): Promise<string>;
}

export function hubIdentity(auth: HubAuthOptions, listen: { host: string | undefined; port: () => number }): HubIdentity {
  const authenticate = createAuthenticate(createVerifier({ secret: auth.secret, ...(auth.jwks ? { jwks: auth.jwks } : {}) }), auth.anonymousRoles);
  const isOriginAllowed = originPolicy(auth.allowedOrigins, listen.port, isLoopbackHost(listen.host));
  return {
    authenticate,
    isOriginAllowed,
    hubOptions: {
      authenticate: (token: string | undefined, _req: IncomingMessage) => authenticate(token),
      sameUser: samePrincipal,
      isOriginAllowed,
    },
    mint: (sub, roles, ttlSeconds) => mintToken(auth.secret, { sub, roles, ttlSeconds }),
  };
}
