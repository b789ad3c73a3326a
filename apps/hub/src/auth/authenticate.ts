import type { Role } from '@cam/protocol';
import { anonymousPrincipal, type Principal } from './principal';
import { TokenError, type TokenVerifier } from './verify';

// The SignalR layer's authenticate hook: a token gives its principal (or a 401 saying why it was
// refused); no token gives the anonymous principal, or a 401 when anonymous connections are refused.

export type Authenticate = (token: string | undefined) => Promise<Principal>;

export function createAuthenticate(verify: TokenVerifier, anonymousRoles: readonly Role[] | null): Authenticate {
  const anonymous = anonymousRoles ? anonymousPrincipal(anonymousRoles) : undefined;
  return async (token) => {
    if (token === undefined || token === '') {
      if (!anonymous) throw new TokenError('this hub refuses anonymous connections (CAM_ANON_ROLES=none); present an access token');
      return anonymous;
    }
    return verify(token);
  };
}
