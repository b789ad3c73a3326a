import { parseRoles, type Role } from '@cam/protocol';
import { SignJWT } from 'jose';

// Minting the hub's own tokens: HS256 JWTs with the claims the hub checks (sub, roles, aud 'cam',
// exp). The hub mints them for its embedded worker and services, `cam token` for external programs.

/** The audience every CAM token carries and the hub requires. */
export const TOKEN_AUDIENCE = 'cam';
/** The environment variable a hub client reads its token from. */
export const TOKEN_ENV = 'CAM_TOKEN';
/** Longest lifetime a minted token may have (one year). */
export const MAX_TTL_SECONDS = 366 * 24 * 3600;
export const MAX_SUB_LENGTH = 256;

export interface MintOptions {
  sub: string;
  roles: readonly Role[];
  /** Lifetime in seconds, 1 to MAX_TTL_SECONDS. */
  ttlSeconds: number;
  /** Issue time, seconds since the epoch; default now. */
  now?: number;
}

/** Checks a subject: 1-256 printable characters. */
export function checkSub(sub: unknown): string {
  if (typeof sub !== 'string' || sub.length === 0) throw new RangeError('sub: must be a non-empty string');
  if (sub.length > MAX_SUB_LENGTH) throw new RangeError(`sub: ${sub.length} characters, at most ${MAX_SUB_LENGTH}`);
  if ([...sub].some((c) => c.charCodeAt(0) < 0x20 || c.charCodeAt(0) === 0x7f)) throw new RangeError('sub: must not contain control characters');
  return sub;
}

export async function mintToken(key: Uint8Array, options: MintOptions): Promise<string> {
  const sub = checkSub(options.sub);
  const roles = parseRoles(options.roles);
  const ttl = options.ttlSeconds;
  if (!Number.isInteger(ttl) || ttl < 1 || ttl > MAX_TTL_SECONDS) {
    throw new RangeError(`ttl: must be a whole number of seconds from 1 to ${MAX_TTL_SECONDS}, got ${ttl}`);
  }
  const now = options.now ?? Math.floor(Date.now() / 1000);
  return new SignJWT({ roles })
    .setProtectedHeader({ alg: 'HS256', typ: 'JWT' })
    .setSubject(sub)
    .setAudience(TOKEN_AUDIENCE)
    .setIssuedAt(now)
    .setExpirationTime(now + ttl)
    .sign(key);
}

const UNITS: Record<string, number> = { s: 1, m: 60, h: 3600, d: 86_400 };

/** '90', '90s', '15m', '1h', '7d' -> seconds; the error names the flag and the limit. */
export function parseTtl(text: string, what = '--ttl'): number {
  const m = /^(\d+)([smhd]?)$/.exec(text.trim());
  if (!m) throw new RangeError(`${what}: '${text}' is not a duration (e.g. 90s, 15m, 1h, 7d)`);
  const seconds = Number(m[1]) * UNITS[m[2] || 's'];
  if (seconds < 1 || seconds > MAX_TTL_SECONDS) throw new RangeError(`${what}: ${text} is out of range (1 s to 366 d)`);
  return seconds;
}
