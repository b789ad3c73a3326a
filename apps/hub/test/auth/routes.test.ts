// The plain HTTP routes: /metrics behind CAM_METRICS_TOKEN, /diag only when asked for, and /whoami
// answering the principal of the presented token.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import { startHub } from '../../src/server';
import { negotiate, SECRET, sign, startAuthHub } from './helpers';

describe('/metrics', () => {
  it('is open without CAM_METRICS_TOKEN', async () => {
    const hub = await startAuthHub();
    try {
      const res = await fetch(`${hub.url}/metrics`);
      expect(res.status).toBe(200);
      expect(await res.text()).toContain('cam_connections');
    } finally {
      await hub.close();
    }
  });

  it('needs Authorization: Bearer <CAM_METRICS_TOKEN> when it is set', async () => {
    const hub = await startAuthHub({ metricsToken: 'scrape-secret-1' });
    try {
      const none = await fetch(`${hub.url}/metrics`);
      expect(none.status).toBe(401);
      const refusal = await none.text();
      expect(refusal).toMatch(/needs Authorization: Bearer <CAM_METRICS_TOKEN>/);
      expect(refusal).not.toContain('cam_connections');
      const wrong = await fetch(`${hub.url}/metrics`, { headers: { Authorization: 'Bearer scrape-secret-2' } });
      expect(wrong.status).toBe(401);
      expect(await wrong.text()).toMatch(/wrong metrics token/);
      const ok = await fetch(`${hub.url}/metrics`, { headers: { Authorization: 'Bearer scrape-secret-1' } });
      expect(ok.status).toBe(200);
      expect(await ok.text()).toContain('cam_connections');
      // The health check stays open.
      expect((await fetch(`${hub.url}/healthz`)).status).toBe(200);
    } finally {
      await hub.close();
    }
  });
});

describe('/diag', () => {
  it('is mapped only when asked for (CAM_DIAG=1)', async () => {
    const prev = process.env.CAM_DIAG;
    delete process.env.CAM_DIAG;
    const hub = await startHub({ port: 0, host: '127.0.0.1', webRoot: '/nonexistent', auth: { secret: SECRET, anonymousRoles: ['pilot'] } });
    try {
      expect((await negotiate(hub)).status).toBe(404);
      expect((await negotiate(hub, { path: '/hub' })).status).toBe(200);
    } finally {
      await hub.close();
      if (prev !== undefined) process.env.CAM_DIAG = prev;
    }
  });
});

describe('/whoami', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startAuthHub({ anonymousRoles: ['viewer', 'pilot'] });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('answers the principal of the token in the header or the query, or anonymous', async () => {
    const token = await sign({ sub: 'carol', claims: { roles: ['operator'] } });
    const header = await fetch(`${hub.url}/whoami`, { headers: { Authorization: `Bearer ${token}` } });
    expect(header.status).toBe(200);
    expect(await header.json()).toEqual({ sub: 'carol', roles: ['operator'], anonymous: false });
    const query = await fetch(`${hub.url}/whoami?access_token=${token}`);
    expect(await query.json()).toEqual({ sub: 'carol', roles: ['operator'], anonymous: false });
    const anon = await fetch(`${hub.url}/whoami`);
    expect(await anon.json()).toEqual({ sub: 'anonymous', roles: ['viewer', 'pilot'], anonymous: true });
  });

  it('answers 401 with the reason for a bad token', async () => {
    const res = await fetch(`${hub.url}/whoami`, { headers: { Authorization: `Bearer ${await sign({ expiresIn: -5 })}` } });
    expect(res.status).toBe(401);
    expect(await res.text()).toMatch(/has expired/);
  });
});
