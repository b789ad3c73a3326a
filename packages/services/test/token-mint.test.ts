// The token maths the hub and `cam token` share: lifetimes, subjects, and the claims a minted token carries.
import { decodeJwt, decodeProtectedHeader } from 'jose';
import { describe, expect, it } from 'vitest';
import { checkSub, MAX_TTL_SECONDS, mintToken, parseTtl } from '../src/auth/index';

describe('token minting', () => {
  it('parses lifetimes with units and refuses the rest, naming the flag', () => {
    expect(parseTtl('90')).toBe(90);
    expect(parseTtl('90s')).toBe(90);
    expect(parseTtl('15m')).toBe(900);
    expect(parseTtl('1h')).toBe(3600);
    expect(parseTtl('7d')).toBe(7 * 86_400);
    expect(parseTtl('366d')).toBe(MAX_TTL_SECONDS);
    expect(() => parseTtl('367d')).toThrow('--ttl: 367d is out of range (1 s to 366 d)');
    expect(() => parseTtl('0')).toThrow('out of range');
    expect(() => parseTtl('1w')).toThrow("--ttl: '1w' is not a duration");
    expect(() => parseTtl('-5m', 'CAM_TTL')).toThrow("CAM_TTL: '-5m' is not a duration");
  });

  it('checks subjects', () => {
    expect(checkSub('worker-embedded-1')).toBe('worker-embedded-1');
    expect(() => checkSub('')).toThrow('sub: must be a non-empty string');
    expect(() => checkSub('x'.repeat(257))).toThrow('sub: 257 characters, at most 256');
    expect(() => checkSub('a\u0000b')).toThrow('control characters');
  });

  it('mints HS256 with sub, roles, aud cam, iat and exp', async () => {
    const token = await mintToken(new Uint8Array(32).fill(7), { sub: 'svc', roles: ['service', 'service', 'pilot'], ttlSeconds: 60, now: 1_800_000_000 });
    expect(decodeProtectedHeader(token)).toEqual({ alg: 'HS256', typ: 'JWT' });
    expect(decodeJwt(token)).toEqual({ sub: 'svc', roles: ['service', 'pilot'], aud: 'cam', iat: 1_800_000_000, exp: 1_800_000_060 });
    await expect(mintToken(new Uint8Array(32), { sub: 'x', roles: ['pilot', 'king' as never], ttlSeconds: 60 })).rejects.toThrow("roles: unknown role 'king'");
  });
});
