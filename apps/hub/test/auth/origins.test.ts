// Browser origins: by default the hub's own origin (localhost and 127.0.0.1 on its port) gets a CORS
// grant and its WebSockets; a foreign origin gets no grant, 403 on hub requests and on its WebSocket
// upgrade. Requests without an Origin (Node, Java, Python clients) pass. CAM_ALLOWED_ORIGINS replaces the list.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import { parseAllowedOrigins } from '../../src/auth/index';
import type { RunningHub } from '../../src/server';
import { connected, negotiate, startAuthHub, within } from './helpers';

function upgrade(hub: RunningHub, path: string, origin?: string): Promise<number> {
  return within(
    new Promise<number>((resolve) => {
      const ws = new WebSocket(`${hub.url.replace('http', 'ws')}${path}`, origin ? { origin } : {});
      ws.once('unexpected-response', (_req, res) => resolve(res.statusCode ?? 0));
      ws.once('open', () => {
        ws.terminate();
        resolve(101);
      });
      ws.once('error', () => undefined);
    }),
    5000,
    'upgrade answer',
  );
}

async function preflight(hub: RunningHub, origin: string): Promise<Response> {
  return fetch(`${hub.url}/hub/negotiate?negotiateVersion=1`, {
    method: 'OPTIONS',
    headers: { Origin: origin, 'Access-Control-Request-Method': 'POST', 'Access-Control-Request-Headers': 'authorization' },
  });
}

describe('origins, default allow-list', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startAuthHub();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('a foreign origin gets no CORS grant, 403 at negotiate and 403 on its WebSocket upgrade', async () => {
    const foreign = 'http://evil.example';
    const pre = await preflight(hub, foreign);
    expect(pre.headers.get('access-control-allow-origin')).toBeNull();
    expect(pre.headers.get('access-control-allow-credentials')).toBeNull();
    const res = await negotiate(hub, { path: '/hub', origin: foreign });
    expect(res.status).toBe(403);
    expect(res.headers.get('access-control-allow-origin')).toBeNull();
    expect(await res.text()).toContain("origin 'http://evil.example' is not allowed");
    expect(await upgrade(hub, '/hub', foreign)).toBe(403);
    // Another port of localhost is another origin.
    expect(await upgrade(hub, '/diag', `http://localhost:${hub.port + 1}`)).toBe(403);
    // A name rebound to 127.0.0.1 is not the hub's own origin on a loopback-only hub.
    expect(await upgrade(hub, '/diag', `http://rebound.example:${hub.port}`)).toBe(403);
  });

  it('the hub own origins get the grant and their WebSockets', async () => {
    for (const origin of [`http://localhost:${hub.port}`, `http://127.0.0.1:${hub.port}`]) {
      const pre = await preflight(hub, origin);
      expect(pre.headers.get('access-control-allow-origin')).toBe(origin);
      const res = await negotiate(hub, { path: '/hub', origin });
      expect(res.status).toBe(200);
      expect(res.headers.get('access-control-allow-origin')).toBe(origin);
      expect(await upgrade(hub, '/diag', origin)).toBe(101);
    }
  });

  it('requests without an Origin are allowed (the official Node client sends none)', async () => {
    expect(await upgrade(hub, '/diag')).toBe(101);
    const c = await connected(hub, 'LongPolling');
    expect(await c.invoke('Echo', 7)).toBe(7);
    await c.stop();
  });
});

describe('CAM_ALLOWED_ORIGINS', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startAuthHub({ allowedOrigins: parseAllowedOrigins('https://ops.example.org, http://localhost:5173') });
  });
  afterAll(async () => {
    await hub.close();
  });

  it('allows exactly the listed origins', async () => {
    expect(await upgrade(hub, '/diag', 'https://ops.example.org')).toBe(101);
    expect(await upgrade(hub, '/diag', 'http://localhost:5173')).toBe(101);
    expect((await preflight(hub, 'https://ops.example.org')).headers.get('access-control-allow-origin')).toBe('https://ops.example.org');
    expect(await upgrade(hub, '/diag', `http://localhost:${hub.port}`)).toBe(403);
    expect(await upgrade(hub, '/diag', 'http://ops.example.org')).toBe(403);
  });

  it('refuses values that are not origins, naming the variable', () => {
    expect(() => parseAllowedOrigins('https://ok.example, https://x.example/path')).toThrow("CAM_ALLOWED_ORIGINS: 'https://x.example/path' is not an origin");
    expect(() => parseAllowedOrigins('not a url')).toThrow("CAM_ALLOWED_ORIGINS: 'not a url' is not an origin");
    expect(parseAllowedOrigins('')).toBeUndefined();
    expect(parseAllowedOrigins('HTTPS://Ops.Example.org:443')).toEqual(['https://ops.example.org']);
  });
});
