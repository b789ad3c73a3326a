// The hub key: generated on first start into the key file (mode 0600, folder 0700), the same key on
// the next start (tokens survive a restart), refused when others can read it; CAM_AUTH_SECRET wins
// and must be long enough.
import { chmodSync, mkdtempSync, readFileSync, rmSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { hubKey, keyFilePath, mintToken } from '@cam/services/auth';
import { afterAll, describe, expect, it } from 'vitest';
import { authFromEnv } from '../../src/auth/index';
import { startHub } from '../../src/server';
import { connected, serverPrincipal } from './helpers';

describe('hub key file', () => {
  const dir = mkdtempSync(path.join(tmpdir(), 'cam-key-'));
  afterAll(() => rmSync(dir, { recursive: true, force: true }));

  it('is generated with mode 0600 on first start and reused on restart, so a token survives it', async () => {
    const file = path.join(dir, 'state', 'cam-sim', 'hub.key');
    const env = { CAM_AUTH_KEY_FILE: file };
    const first = authFromEnv(env, '127.0.0.1');
    expect(first.keyCreated).toBe(true);
    expect(first.keySource).toBe(file);
    expect(statSync(file).mode & 0o777).toBe(0o600);
    expect(statSync(path.dirname(file)).mode & 0o777).toBe(0o700);
    const hub1 = await startHub({ port: 0, host: '127.0.0.1', diag: true, webRoot: '/nonexistent', auth: first.options });
    const token = await hub1.mintToken('survivor', ['pilot'], 600);
    await hub1.close();

    const content = readFileSync(file, 'utf8');
    const second = authFromEnv(env, '127.0.0.1');
    expect(second.keyCreated).toBe(false);
    expect(readFileSync(file, 'utf8')).toBe(content);
    const hub2 = await startHub({ port: 0, host: '127.0.0.1', diag: true, webRoot: '/nonexistent', auth: second.options });
    try {
      const c = await connected(hub2, 'WebSockets', token);
      expect(serverPrincipal(hub2, (await c.invoke('ConnectionId')) as string)).toEqual({ sub: 'survivor', roles: ['pilot'], anonymous: false });
      await c.stop();
    } finally {
      await hub2.close();
    }
  });

  it('is refused when others may read it', () => {
    const file = path.join(dir, 'open.key');
    hubKey({ CAM_AUTH_KEY_FILE: file });
    chmodSync(file, 0o644);
    expect(() => hubKey({ CAM_AUTH_KEY_FILE: file })).toThrow(/readable by others \(mode 0644\); run chmod 600/);
  });

  it('defaults under XDG_STATE_HOME, else ~/.local/state', () => {
    expect(keyFilePath({ XDG_STATE_HOME: '/var/lib/x' })).toBe('/var/lib/x/cam-sim/hub.key');
    expect(keyFilePath({})).toMatch(/\.local\/state\/cam-sim\/hub\.key$/);
    expect(keyFilePath({ CAM_AUTH_KEY_FILE: '/etc/cam/k', XDG_STATE_HOME: '/var/lib/x' })).toBe('/etc/cam/k');
  });

  it('CAM_AUTH_SECRET wins over the file and must be at least 32 characters', async () => {
    const file = path.join(dir, 'unused.key');
    const k = hubKey({ CAM_AUTH_SECRET: 's'.repeat(32), CAM_AUTH_KEY_FILE: file });
    expect(k.source).toBe('CAM_AUTH_SECRET');
    expect(() => statSync(file)).toThrow();
    expect(() => hubKey({ CAM_AUTH_SECRET: 'short' })).toThrow('CAM_AUTH_SECRET must be at least 32 characters, got 5');
    await expect(mintToken(k.key, { sub: 'a', roles: ['pilot'], ttlSeconds: 0 })).rejects.toThrow(/ttl: .*from 1 to/);
  });
});
