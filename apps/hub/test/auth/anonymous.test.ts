// Connections without a token: the roles of CAM_ANON_ROLES (defaults by the listening host), or 401
// with the reason when it is `none`; bad values are refused with the names of the unknown roles.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import { defaultAnonymousRoles, isLoopbackHost, parseAnonymousRoles } from '../../src/auth/index';
import type { RunningHub } from '../../src/server';
import { client, connected, negotiate, serverPrincipal, sign, startAuthHub, within } from './helpers';

describe('anonymous connections', () => {
  it('default roles: pilot,operator on loopback only, pilot on other interfaces', () => {
    for (const h of ['127.0.0.1', 'localhost', '::1', '[::1]', '127.1.2.3']) expect(isLoopbackHost(h)).toBe(true);
    for (const h of [undefined, '', '0.0.0.0', '::', '192.168.1.5', 'example.org']) expect(isLoopbackHost(h)).toBe(false);
    expect(defaultAnonymousRoles('127.0.0.1')).toEqual(['pilot', 'operator']);
    expect(defaultAnonymousRoles('0.0.0.0')).toEqual(['pilot']);
    expect(parseAnonymousRoles(undefined, '127.0.0.1')).toEqual(['pilot', 'operator']);
    expect(parseAnonymousRoles('', undefined)).toEqual(['pilot']);
    expect(parseAnonymousRoles(' viewer , pilot,viewer', undefined)).toEqual(['viewer', 'pilot']);
    expect(parseAnonymousRoles('none', '127.0.0.1')).toBeNull();
    expect(parseAnonymousRoles('NONE', '127.0.0.1')).toBeNull();
    expect(() => parseAnonymousRoles('pilot,admin', undefined)).toThrow("CAM_ANON_ROLES: unknown role 'admin'; known roles are viewer, pilot, operator, service, worker, bridge");
  });

  describe('with roles', () => {
    let hub: RunningHub;
    beforeAll(async () => {
      hub = await startAuthHub({ anonymousRoles: ['viewer'] });
    });
    afterAll(async () => {
      await hub.close();
    });

    it('a connection without a token is anonymous with those roles', async () => {
      const c = await connected(hub, 'LongPolling');
      try {
        expect(serverPrincipal(hub, (await c.invoke('ConnectionId')) as string)).toEqual({ sub: 'anonymous', roles: ['viewer'], anonymous: true });
      } finally {
        await c.stop();
      }
    });
  });

  describe('CAM_ANON_ROLES=none', () => {
    let hub: RunningHub;
    beforeAll(async () => {
      hub = await startAuthHub({ anonymousRoles: null });
    });
    afterAll(async () => {
      await hub.close();
    });

    it('refuses a connection without a token with 401 and says why, on /hub and /diag', async () => {
      for (const p of ['/hub', '/diag']) {
        const res = await negotiate(hub, { path: p });
        expect(res.status).toBe(401);
        expect(await res.text()).toMatch(/refuses anonymous connections \(CAM_ANON_ROLES=none\)/);
      }
      const c = client(hub, 'WebSockets');
      await expect(within(c.start(), 5000, 'start')).rejects.toThrow(/401/);
      // skipNegotiation WebSockets are checked too.
      const status = await new Promise<number>((resolve, reject) => {
        const ws = new WebSocket(`${hub.url.replace('http', 'ws')}/diag`);
        ws.once('unexpected-response', (_req, res) => resolve(res.statusCode ?? 0));
        ws.once('open', () => reject(new Error('the WebSocket opened')));
        ws.once('error', () => undefined);
      });
      expect(status).toBe(401);
    });

    it('still accepts a token', async () => {
      const c = await connected(hub, 'WebSockets', await sign({ sub: 'ops', claims: { roles: ['operator'] } }));
      try {
        expect(serverPrincipal(hub, (await c.invoke('ConnectionId')) as string).sub).toBe('ops');
      } finally {
        await c.stop();
      }
    });
  });
});
