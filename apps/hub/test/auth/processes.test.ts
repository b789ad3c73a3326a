// Real processes: `cam token` prints a token the hub verifies (same key file), refuses unknown flags
// and roles; `npm start`'s hub (main.ts) with CAM_ANON_ROLES=none still gets its embedded worker
// connected, with the token it minted for it (CAM_TOKEN).
import { spawn, spawnSync, type ChildProcess } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { CLI_MAIN } from '@cam/services/processes';
import { afterAll, describe, expect, it } from 'vitest';
import { authFromEnv } from '../../src/auth/index';
import { startHub } from '../../src/server';
import { connected, negotiate, serverPrincipal, sign, until, within } from './helpers';

const ROOT = fileURLToPath(new URL('../../../../', import.meta.url));
const MAIN = fileURLToPath(new URL('../../src/main.ts', import.meta.url));

function cam(args: string[], env: Record<string, string>): { status: number | null; stdout: string; stderr: string } {
  const r = spawnSync(process.execPath, [CLI_MAIN, ...args], { cwd: ROOT, env: { ...process.env, ...env }, encoding: 'utf8', timeout: 60_000 });
  return { status: r.status, stdout: r.stdout, stderr: r.stderr };
}

describe('cam token', () => {
  const dir = mkdtempSync(path.join(tmpdir(), 'cam-cli-token-'));
  afterAll(() => rmSync(dir, { recursive: true, force: true }));
  const env = { CAM_AUTH_KEY_FILE: path.join(dir, 'hub.key'), CAM_AUTH_SECRET: '' };

  it('prints a token that the hub with the same key verifies, with the roles, sub and ttl asked for', async () => {
    const out = cam(['token', '--role', 'operator', '--role', 'pilot', '--sub', 'script-7', '--ttl', '15m'], env);
    expect(out.stderr).toContain('generated the hub key file');
    expect(out.status).toBe(0);
    const token = out.stdout.trim();
    expect(token.split('.')).toHaveLength(3);
    const payload = JSON.parse(Buffer.from(token.split('.')[1], 'base64url').toString()) as { exp: number; iat: number; aud: string };
    expect(payload.exp - payload.iat).toBe(900);
    expect(payload.aud).toBe('cam');
    const hub = await startHub({ port: 0, host: '127.0.0.1', diag: true, webRoot: '/nonexistent', auth: authFromEnv(env, '127.0.0.1').options });
    try {
      const c = await connected(hub, 'WebSockets', token);
      expect(serverPrincipal(hub, (await c.invoke('ConnectionId')) as string)).toEqual({ sub: 'script-7', roles: ['operator', 'pilot'], anonymous: false });
      await c.stop();
      // A token of another key is refused by this hub.
      expect((await negotiate(hub, { token: await sign() })).status).toBe(401);
    } finally {
      await hub.close();
    }
  });

  it('processes that create the key file at the same moment all end up with one key', async () => {
    const shared = { CAM_AUTH_KEY_FILE: path.join(dir, 'race', 'hub.key'), CAM_AUTH_SECRET: '' };
    const run = () =>
      new Promise<string>((resolve, reject) => {
        const p = spawn(process.execPath, [CLI_MAIN, 'token', '--role', 'viewer', '--sub', 'racer'], { cwd: ROOT, env: { ...process.env, ...shared }, stdio: ['ignore', 'pipe', 'pipe'] });
        let out = '';
        let err = '';
        p.stdout.on('data', (d: Buffer) => (out += d.toString()));
        p.stderr.on('data', (d: Buffer) => (err += d.toString()));
        p.once('exit', (code) => (code === 0 ? resolve(out.trim()) : reject(new Error(`cam token exited ${code}: ${err}`))));
      });
    const tokens = await within(Promise.all([run(), run(), run(), run()]), 60_000, 'four cam token processes');
    const hub = await startHub({ port: 0, host: '127.0.0.1', diag: true, webRoot: '/nonexistent', auth: authFromEnv(shared, '127.0.0.1').options });
    try {
      for (const token of tokens) expect((await negotiate(hub, { token })).status).toBe(200);
    } finally {
      await hub.close();
    }
  });

  it('refuses unknown flags, unknown roles, a missing role and a bad ttl, exit code 1', () => {
    const flag = cam(['token', '--role', 'pilot', '--admin'], env);
    expect(flag.status).toBe(1);
    expect(flag.stderr).toMatch(/cam token: unknown option --admin/);
    const role = cam(['token', '--role', 'pilot,wizard'], env);
    expect(role.status).toBe(1);
    expect(role.stderr).toContain("--role: unknown role 'wizard'");
    const none = cam(['token'], env);
    expect(none.status).toBe(1);
    expect(none.stderr).toContain('give at least one --role');
    const ttl = cam(['token', '--role', 'viewer', '--ttl', '400d'], env);
    expect(ttl.status).toBe(1);
    expect(ttl.stderr).toContain('--ttl: 400d is out of range');
    expect(cam(['token', '--help'], env).stdout).toContain('usage: cam token');
  });
});

describe('the embedded worker with CAM_ANON_ROLES=none', () => {
  let hub: ChildProcess | undefined;
  afterAll(async () => {
    if (hub && hub.exitCode === null) {
      const exited = new Promise((r) => hub!.once('exit', r));
      hub.kill('SIGTERM');
      await within(exited, 10_000, 'hub exit');
    }
  });

  it('connects with the token the hub minted for it', async () => {
    const secret = 'e'.repeat(48);
    hub = spawn(process.execPath, ['--import', 'tsx', MAIN], {
      cwd: ROOT,
      env: { ...process.env, PORT: '0', HOST: '127.0.0.1', CAM_WORKERS: '1', CAM_SERVICES: '0', CAM_ANON_ROLES: 'none', CAM_AUTH_SECRET: secret, CAM_METRICS_TOKEN: 'm' },
      stdio: ['ignore', 'pipe', 'pipe'],
    });
    let out = '';
    hub.stdout!.on('data', (d: Buffer) => (out += d.toString()));
    hub.stderr!.on('data', (d: Buffer) => (out += d.toString()));
    const url = await until(() => /CAM hub listening on (\S+)/.exec(out)?.[1], 30_000, 'hub listening', { everyMs: 50 });
    expect(out).toContain('anonymous connections: refused');
    // Anonymous is refused...
    expect((await fetch(`${url}/hub/negotiate?negotiateVersion=1`, { method: 'POST' })).status).toBe(401);
    // ...and the worker is connected all the same (it said Hello as a worker).
    await until(
      async () => {
        const text = await (await fetch(`${url}/metrics`, { headers: { Authorization: 'Bearer m' } })).text();
        return /cam_connections\{owner_kind="worker"\} 1/.test(text) || undefined;
      },
      30_000,
      'the embedded worker is connected',
      { everyMs: 200 },
    );
    expect(out).not.toMatch(/401|Unauthorized/);
  });
});
