import { createHash, randomBytes, timingSafeEqual } from 'node:crypto';

// Owner tokens: the secret that proves an ownerId. Random (never derived from the id, so whoever
// first asks for a forgotten id learns nothing of its old owner's secret), 256 bits, base64url.

export function newOwnerToken(): string {
  return randomBytes(32).toString('base64url');
}

/** Constant-time equality of two tokens of any lengths (both are hashed to 32 bytes first). */
export function sameOwnerToken(expected: string, presented: string | undefined): boolean {
  if (presented === undefined) return false;
  const a = createHash('sha256').update(expected).digest();
  const b = createHash('sha256').update(presented).digest();
  return timingSafeEqual(a, b);
}
