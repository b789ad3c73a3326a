// Asymmetric tokens: a JWKS file (CAM_AUTH_JWKS) with an ES256 and an RS256 public key; tokens
// signed with their private keys connect, one signed with another key is refused, and a JWKS file
// that holds a private key or no keys is refused at start with a message naming the variable.
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { exportJWK, generateKeyPair } from 'jose';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { authFromEnv } from '../../src/auth/index';
import { startHub, type RunningHub } from '../../src/server';
import { connected, negotiate, serverPrincipal, sign } from './helpers';

describe('JWKS file', () => {
  const dir = mkdtempSync(path.join(tmpdir(), 'cam-jwks-'));
  let hub: RunningHub;
  let es: CryptoKey;
  let rs: CryptoKey;
  beforeAll(async () => {
    const esPair = await generateKeyPair('ES256');
    const rsPair = await generateKeyPair('RS256');
    es = esPair.privateKey;
    rs = rsPair.privateKey;
    const keys = [
      { ...(await exportJWK(esPair.publicKey)), kid: 'es-1', alg: 'ES256', use: 'sig' },
      { ...(await exportJWK(rsPair.publicKey)), kid: 'rs-1', alg: 'RS256', use: 'sig' },
    ];
    const file = path.join(dir, 'jwks.json');
    writeFileSync(file, JSON.stringify({ keys }));
    const env = { CAM_AUTH_SECRET: 'x'.repeat(40), CAM_AUTH_JWKS: file, CAM_ANON_ROLES: 'none' };
    hub = await startHub({ port: 0, host: '127.0.0.1', diag: true, webRoot: '/nonexistent', auth: authFromEnv(env, '127.0.0.1').options });
  });
  afterAll(async () => {
    await hub.close();
    rmSync(dir, { recursive: true, force: true });
  });

  it.each([
    ['ES256', 'es-1'],
    ['RS256', 'rs-1'],
  ])('a %s token signed with the JWKS key connects with its principal', async (alg, kid) => {
    const token = await sign({ key: alg === 'ES256' ? es : rs, alg, kid, sub: `idp-${alg}`, claims: { roles: ['bridge'] } });
    const c = await connected(hub, 'WebSockets', token);
    try {
      expect(serverPrincipal(hub, (await c.invoke('ConnectionId')) as string)).toEqual({ sub: `idp-${alg}`, roles: ['bridge'], anonymous: false });
    } finally {
      await c.stop();
    }
  });

  it('refuses a token signed with a key that is not in the file', async () => {
    const other = await generateKeyPair('ES256');
    const res = await negotiate(hub, { token: await sign({ key: other.privateKey, alg: 'ES256', kid: 'es-1' }) });
    expect(res.status).toBe(401);
    expect(await res.text()).toMatch(/signature does not verify/);
    const unknownKid = await negotiate(hub, { token: await sign({ key: other.privateKey, alg: 'ES256', kid: 'nobody' }) });
    expect(unknownKid.status).toBe(401);
    expect(await unknownKid.text()).toMatch(/no key of the JWKS file/);
  });

  it('the hub key still verifies HS256 tokens beside the JWKS', async () => {
    const res = await negotiate(hub, { token: await sign({ key: new TextEncoder().encode('x'.repeat(40)) }) });
    expect(res.status).toBe(200);
  });

  it('refuses a JWKS file with a private key, without keys, or unreadable', async () => {
    const priv = await exportJWK((await generateKeyPair('ES256', { extractable: true })).privateKey);
    const bad = path.join(dir, 'private.json');
    writeFileSync(bad, JSON.stringify({ keys: [priv] }));
    const env = (file: string) => ({ CAM_AUTH_SECRET: 'x'.repeat(40), CAM_AUTH_JWKS: file });
    expect(() => authFromEnv(env(bad), undefined)).toThrow(/CAM_AUTH_JWKS: .*private key/);
    writeFileSync(bad, JSON.stringify({ keys: [] }));
    expect(() => authFromEnv(env(bad), undefined)).toThrow(/CAM_AUTH_JWKS: .*at least one JWK/);
    expect(() => authFromEnv(env(path.join(dir, 'missing.json')), undefined)).toThrow(/CAM_AUTH_JWKS: cannot read/);
  });
});
