// Negotiate versions, skipNegotiation, CORS and the bearer-token authenticate hook, with the
// official client where it can show the behaviour and raw HTTP/WebSocket where it cannot.
import * as signalR from '@microsoft/signalr';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { RunningHub } from '../../src/server';
import { MATRIX, buildClient, connect, diagEndpoint, startDiag, stopAll, within } from './helpers';

describe('negotiate', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startDiag();
  });
  afterAll(async () => {
    await hub.close();
  });

  it('version 1 answers a connectionId and a separate secret connectionToken, as JSON', async () => {
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { method: 'POST' });
    expect(res.status).toBe(200);
    expect(res.headers.get('content-type')).toMatch(/^application\/json/);
    const body = await res.json();
    expect(body.negotiateVersion).toBe(1);
    expect(typeof body.connectionId).toBe('string');
    expect(typeof body.connectionToken).toBe('string');
    expect(body.connectionToken).not.toBe(body.connectionId);
    expect(body).not.toHaveProperty('ProtocolVersion');
    expect(body).not.toHaveProperty('useStatefulReconnect');
    expect(body.availableTransports).toEqual([
      { transport: 'WebSockets', transferFormats: ['Text', 'Binary'] },
      { transport: 'ServerSentEvents', transferFormats: ['Text'] },
      { transport: 'LongPolling', transferFormats: ['Text', 'Binary'] },
    ]);
  });

  it('version 0 answers the connectionId only, with negotiateVersion 0, and the id works on a WebSocket', async () => {
    const res = await fetch(`${hub.url}/diag/negotiate`, { method: 'POST' });
    const body = await res.json();
    expect(body.negotiateVersion).toBe(0);
    expect(body).not.toHaveProperty('connectionToken');
    const ws = new WebSocket(`${hub.url.replace('http', 'ws')}/diag?id=${body.connectionId}`);
    try {
      await within(new Promise((r, j) => ws.once('open', r).once('error', j)), 5000, 'open');
      const frames: string[] = [];
      const got = within(
        new Promise<void>((resolve) =>
          ws.on('message', (d) => {
            frames.push(d.toString());
            if (frames.join('').split('\x1e').length > 2) resolve();
          }),
        ),
        5000,
        'handshake answer and completion',
      );
      ws.send('{"protocol":"json","version":0}\x1e{"type":1,"invocationId":"1","target":"ConnectionId","arguments":[]}\x1e');
      await got;
      const records = frames.join('').split('\x1e').filter(Boolean).map((r) => JSON.parse(r));
      expect(records[0]).toEqual({});
      expect(records[1]).toEqual({ type: 3, invocationId: '1', result: body.connectionId });
    } finally {
      ws.terminate();
    }
  });

  it('the official client works with skipNegotiation over WebSockets', async () => {
    for (const protocol of ['json', 'messagepack'] as const) {
      const c = await connect(hub, {
        variant: { transport: 'WebSockets', protocol },
        http: { skipNegotiation: true, transport: signalR.HttpTransportType.WebSockets },
      });
      try {
        expect(await c.invoke('Echo', { p: protocol })).toEqual({ p: protocol });
        expect(diagEndpoint(hub).connectionIds()).toContain(await c.invoke('ConnectionId'));
      } finally {
        await stopAll(c);
      }
    }
  });

  it('answers CORS preflight and requests with the origin echoed and credentials allowed', async () => {
    // An origin of the hub's default allow-list (apps/hub/test/auth/origins.test.ts covers refusals).
    const origin = `http://localhost:${hub.port}`;
    const pre = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, {
      method: 'OPTIONS',
      headers: {
        Origin: origin,
        'Access-Control-Request-Method': 'POST',
        'Access-Control-Request-Headers': 'x-signalr-user-agent, authorization',
      },
    });
    expect(pre.status).toBe(204);
    expect(pre.headers.get('access-control-allow-origin')).toBe(origin);
    expect(pre.headers.get('access-control-allow-credentials')).toBe('true');
    const allowed = pre.headers.get('access-control-allow-headers')!.toLowerCase();
    for (const h of ['authorization', 'x-requested-with', 'x-signalr-user-agent', 'content-type']) {
      expect(allowed).toContain(h);
    }
    expect(pre.headers.get('access-control-allow-methods')).toContain('POST');
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, {
      method: 'POST',
      headers: { Origin: origin },
    });
    expect(res.headers.get('access-control-allow-origin')).toBe(origin);
    expect(res.headers.get('access-control-allow-credentials')).toBe('true');
  });
});

describe('authenticate hook', () => {
  let hub: RunningHub;
  const seen: (string | undefined)[] = [];
  beforeAll(async () => {
    hub = await startDiag({
      authenticate(token) {
        seen.push(token);
        if (token === 'good-token') return { name: 'pilot' };
        if (token === 'throws') throw new Error('token expired');
        return false;
      },
    });
  });
  afterAll(async () => {
    await hub.close();
  });

  it.each(MATRIX)('accepts a good bearer token over $transport/$protocol and exposes the user', async (variant) => {
    const c = await connect(hub, { variant, http: { accessTokenFactory: () => 'good-token' } });
    try {
      const conn = diagEndpoint(hub).connections.get(c.connectionId!)!;
      expect(conn.context.user).toEqual({ name: 'pilot' });
      expect(conn.context.transport).toBe(variant.transport);
      expect(conn.context.protocol).toBe(variant.protocol);
      expect(await c.invoke('Echo', 1)).toBe(1);
    } finally {
      await stopAll(c);
    }
  });

  it('refuses a bad or missing token with 401', async () => {
    const bad = buildClient(hub, { http: { accessTokenFactory: () => 'bad-token' } });
    await expect(within(bad.start(), 5000, 'start')).rejects.toThrow(/401/);
    const none = buildClient(hub);
    await expect(within(none.start(), 5000, 'start')).rejects.toThrow(/401/);
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, {
      method: 'POST',
      headers: { Authorization: 'Bearer throws' },
    });
    expect(res.status).toBe(401);
    expect(await res.text()).toContain('token expired');
  });

  it('reads the token from access_token in the query, and checks skipNegotiation WebSockets too', async () => {
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1&access_token=good-token`, { method: 'POST' });
    expect(res.status).toBe(200);
    const ok = await connect(hub, {
      http: { skipNegotiation: true, transport: signalR.HttpTransportType.WebSockets, accessTokenFactory: () => 'good-token' },
    });
    await stopAll(ok);
    const refused = buildClient(hub, {
      http: { skipNegotiation: true, transport: signalR.HttpTransportType.WebSockets, accessTokenFactory: () => 'bad-token' },
    });
    await expect(within(refused.start(), 5000, 'start')).rejects.toThrow();
    expect(seen).toContain('bad-token');
  });
});
