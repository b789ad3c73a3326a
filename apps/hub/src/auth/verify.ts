import { parseRoles } from '@cam/protocol';
import { checkSub, TOKEN_AUDIENCE } from '@cam/services/auth';
import { createLocalJWKSet, errors, jwtVerify, type JSONWebKeySet, type JWTVerifyGetKey } from 'jose';
import type { Principal } from './principal';

// Verifying a bearer token into a principal. HS256 tokens are checked with the hub key; tokens signed
// with an asymmetric algorithm are checked with the keys of the JWKS file, when one is configured.
// Every refusal says why, so a 401 tells the client what to fix.

export const ASYMMETRIC_ALGORITHMS = ['RS256', 'RS384', 'RS512', 'PS256', 'PS384', 'PS512', 'ES256', 'ES384', 'ES512', 'EdDSA', 'Ed25519'];

export interface VerifierKeys {
  /** The hub key (HS256). */
  secret: Uint8Array;
  /** Public keys for asymmetric tokens. */
  jwks?: JSONWebKeySet;
}

export class TokenError extends Error {}

export type TokenVerifier = (token: string) => Promise<Principal>;

export function createVerifier(keys: VerifierKeys): TokenVerifier {
  const jwks = keys.jwks ? createLocalJWKSet(keys.jwks) : undefined;
  // Asymmetric algorithms stay listed without a JWKS, so such a token is refused by getKey, with the reason.
  const algorithms = ['HS256', ...ASYMMETRIC_ALGORITHMS];
  const getKey: JWTVerifyGetKey = async (header, token) => {
    if (header.alg === 'HS256') return keys.secret;
    if (!jwks) throw new TokenError(`the access token is signed with ${header.alg}, but this hub has no JWKS file (CAM_AUTH_JWKS) for asymmetric keys`);
    return jwks(header, token);
  };
  return async (token) => {
    let payload;
    try {
      ({ payload } = await jwtVerify(token, getKey, { audience: TOKEN_AUDIENCE, algorithms, requiredClaims: ['exp', 'sub'] }));
    } catch (error) {
      throw new TokenError(describe(error));
    }
    if (!Array.isArray(payload.roles)) throw new TokenError("the access token has no 'roles' claim (an array of role names)");
    try {
      return Object.freeze({ sub: checkSub(payload.sub), roles: Object.freeze(parseRoles(payload.roles, "the access token's roles claim")), anonymous: false });
    } catch (error) {
      throw new TokenError((error as Error).message.replace(/^sub:/, "the access token's sub claim:"));
    }
  };
}

function describe(error: unknown): string {
  if (error instanceof TokenError) return error.message;
  if (error instanceof errors.JWTExpired) return `the access token has expired (exp ${String(error.payload.exp)})`;
  if (error instanceof errors.JWTClaimValidationFailed) {
    if (error.claim === 'aud') return `the access token's audience is not '${TOKEN_AUDIENCE}'`;
    return `the access token's ${error.claim} claim is invalid: ${error.reason === 'missing' ? 'missing' : error.message}`;
  }
  if (error instanceof errors.JWSSignatureVerificationFailed) return "the access token's signature does not verify";
  if (error instanceof errors.JWKSNoMatchingKey) return 'no key of the JWKS file matches the access token';
  if (error instanceof errors.JOSEAlgNotAllowed) return `the access token's algorithm is not accepted (${(error as Error).message})`;
  if (error instanceof errors.JWSInvalid || error instanceof errors.JWTInvalid || error instanceof errors.JOSENotSupported) {
    return `the access token is malformed: ${(error as Error).message}`;
  }
  return `the access token was refused: ${(error as Error).message}`;
}
