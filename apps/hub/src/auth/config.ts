import { readFileSync } from 'node:fs';
import type { Role } from '@cam/protocol';
import { hubKey } from '@cam/services/auth';
import type { JSONWebKeySet } from 'jose';
import { parseAnonymousRoles } from './anonymous';
import { parseAllowedOrigins } from './origins';

// The hub's identity settings, from options (tests) or from the environment (main.ts).

export interface HubAuthOptions {
  /** The hub key: verifies HS256 tokens and signs the ones the hub mints. */
  secret: Uint8Array;
  /** Public keys for tokens signed with RS256, ES256 and the other asymmetric algorithms. */
  jwks?: JSONWebKeySet;
  /** Roles of connections without a token; null refuses them with 401. */
  anonymousRoles: readonly Role[] | null;
  /** Browser origins allowed; default the hub's own origin and localhost (see origins.ts). */
  allowedOrigins?: readonly string[];
  /** When set, GET /metrics needs `Authorization: Bearer <metricsToken>`. */
  metricsToken?: string;
}

export interface AuthFromEnv {
  options: HubAuthOptions;
  /** Where the hub key came from ('CAM_AUTH_SECRET' or the key file), for the start-up log. */
  keySource: string;
  keyCreated: boolean;
}

type Env = Readonly<Record<string, string | undefined>>;

/** Reads a JWKS file: JSON with a `keys` array of public JWKs. */
export function loadJwks(file: string): JSONWebKeySet {
  let parsed: unknown;
  try {
    parsed = JSON.parse(readFileSync(file, 'utf8'));
  } catch (error) {
    throw new Error(`CAM_AUTH_JWKS: cannot read ${file} as JSON: ${(error as Error).message}`);
  }
  const keys = (parsed as { keys?: unknown } | null)?.keys;
  if (!Array.isArray(keys) || keys.length === 0 || !keys.every((k) => typeof k === 'object' && k !== null && typeof (k as { kty?: unknown }).kty === 'string')) {
    throw new Error(`CAM_AUTH_JWKS: ${file} must hold {"keys": [...]} with at least one JWK (each with a "kty")`);
  }
  if (keys.some((k) => 'd' in (k as object))) throw new Error(`CAM_AUTH_JWKS: ${file} holds a private key ("d"); give the hub public keys only`);
  return parsed as JSONWebKeySet;
}

/** CAM_AUTH_SECRET / key file, CAM_AUTH_JWKS, CAM_ANON_ROLES, CAM_ALLOWED_ORIGINS, CAM_METRICS_TOKEN. */
export function authFromEnv(env: Env, host: string | undefined): AuthFromEnv {
  const key = hubKey(env);
  const jwks = env.CAM_AUTH_JWKS ? loadJwks(env.CAM_AUTH_JWKS) : undefined;
  const allowedOrigins = parseAllowedOrigins(env.CAM_ALLOWED_ORIGINS);
  const metricsToken = env.CAM_METRICS_TOKEN || undefined;
  return {
    options: {
      secret: key.key,
      anonymousRoles: parseAnonymousRoles(env.CAM_ANON_ROLES, host),
      ...(jwks ? { jwks } : {}),
      ...(allowedOrigins ? { allowedOrigins } : {}),
      ...(metricsToken ? { metricsToken } : {}),
    },
    keySource: key.source,
    keyCreated: key.created,
  };
}
