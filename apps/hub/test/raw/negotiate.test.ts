// Negotiate and connection ids over plain HTTP and bare WebSockets: the reply's shape for both
// negotiate versions, and clear refusals for bad requests, unknown ids and reused ids.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { RawClient, negotiate, negotiateToken, refusedUpgrade, wsUrl } from './raw-client';
import { expectStillServes, startDiagHub, type TestHub } from './hub';

let hub: TestHub;
let witness: RawClient;

beforeAll(async () => {
  hub = await startDiagHub();
  witness = await RawClient.connect(hub.url);
});

afterAll(async () => {
  await witness?.close();
  await hub?.close();
});

describe('negotiate reply', () => {
  it('version 1: connectionId, a different connectionToken, negotiateVersion 1, transports, JSON', async () => {
    const r = await negotiate(hub.url, '/diag', 'negotiateVersion=1');
    expect(r.status).toBe(200);
    expect(r.contentType).toMatch(/^application\/json/);
    expect(r.body.negotiateVersion).toBe(1);
    expect(typeof r.body.connectionId).toBe('string');
    expect(typeof r.body.connectionToken).toBe('string');
    expect(r.body.connectionToken).not.toBe(r.body.connectionId);
    expect(r.body).not.toHaveProperty('ProtocolVersion');
    expect(r.body).not.toHaveProperty('useStatefulReconnect');
    const transports = r.body.availableTransports as Array<{ transport: string; transferFormats: string[] }>;
    const ws = transports.find((t) => t.transport === 'WebSockets');
    expect(ws?.transferFormats).toEqual(expect.arrayContaining(['Text', 'Binary']));
  });

  it('version 0: connectionId only, no connectionToken, negotiateVersion present and 0', async () => {
    for (const query of ['negotiateVersion=0', '']) {
      const r = await negotiate(hub.url, '/diag', query);
      expect(r.status, query).toBe(200);
      expect(r.contentType).toMatch(/^application\/json/);
      expect(r.body.negotiateVersion, query).toBe(0);
      expect(typeof r.body.connectionId).toBe('string');
      expect(r.body, query).not.toHaveProperty('connectionToken');
    }
  });

  it('a version above the highest supported is answered with the highest (1)', async () => {
    const r = await negotiate(hub.url, '/diag', 'negotiateVersion=7');
    expect(r.status).toBe(200);
    expect(r.body.negotiateVersion).toBe(1);
    expect(typeof r.body.connectionToken).toBe('string');
  });

  it('each negotiate gives a fresh connection id and token', async () => {
    const a = await negotiate(hub.url);
    const b = await negotiate(hub.url);
    expect(a.body.connectionId).not.toBe(b.body.connectionId);
    expect(a.body.connectionToken).not.toBe(b.body.connectionToken);
  });

  it('a negotiated v0 id connects a WebSocket (the id is the connection id)', async () => {
    const r = await negotiate(hub.url, '/diag', 'negotiateVersion=0');
    const c = await RawClient.connect(hub.url, 'json', { id: String(r.body.connectionId) });
    const done = await c.invoke('ConnectionId', []);
    expect(done.result).toBe(r.body.connectionId);
    await c.close();
  });

  it('a negotiated v1 token connects a WebSocket, and the hub sees the connectionId, not the token', async () => {
    const r = await negotiate(hub.url, '/diag', 'negotiateVersion=1');
    const c = await RawClient.connect(hub.url, 'json', { id: String(r.body.connectionToken) });
    const done = await c.invoke('ConnectionId', []);
    expect(done.result).toBe(r.body.connectionId);
    await c.close();
  });
});

describe('malformed negotiate', () => {
  for (const bad of ['abc', '-1', '1.5']) {
    it(`negotiateVersion=${bad} is refused with 400 and a message naming the parameter and the value`, async () => {
      const r = await negotiate(hub.url, '/diag', `negotiateVersion=${bad}`);
      expect(r.status).toBe(400);
      expect(r.text).toMatch(/negotiateVersion/);
      expect(r.text).toContain(`'${bad}'`);
      expect(r.body).not.toHaveProperty('connectionId');
      await expectStillServes(witness);
    });
  }

  it('GET on negotiate is refused with 405, an Allow header and a body naming POST', async () => {
    const res = await fetch(`${hub.url}/diag/negotiate?negotiateVersion=1`, { signal: AbortSignal.timeout(5_000) });
    const text = await res.text();
    expect(res.status).toBe(405);
    expect(text).toMatch(/POST/);
    expect(text).not.toMatch(/connectionId/);
    // RFC 9110 section 15.5.6: a 405 response must carry Allow.
    expect(res.headers.get('allow')).toMatch(/POST/);
    await expectStillServes(witness);
  });

  it('negotiate on a path with no hub is 404', async () => {
    const r = await negotiate(hub.url, '/no-such-hub', 'negotiateVersion=1');
    expect(r.status).toBe(404);
    await expectStillServes(witness);
  });
});

describe('unknown connection ids', () => {
  it('a WebSocket upgrade with an id that was never negotiated is refused with 404', async () => {
    const r = await refusedUpgrade(wsUrl(hub.url, '/diag', 'never-negotiated'));
    expect(r.status).toBe(404);
    expect(r.body).toMatch(/connection|id/i);
    await expectStillServes(witness);
  });

  it('long polling with an unknown id answers 404 for GET, POST and DELETE', async () => {
    for (const method of ['GET', 'POST', 'DELETE']) {
      const res = await fetch(`${hub.url}/diag?id=never-negotiated`, {
        method,
        body: method === 'POST' ? '{"type":6}\x1e' : undefined,
        signal: AbortSignal.timeout(5_000),
      });
      expect(res.status, method).toBe(404);
      await res.arrayBuffer();
    }
    await expectStillServes(witness);
  });

  it('the connection id (not the token) is not accepted as the id under negotiate v1', async () => {
    const { connectionId } = await negotiateToken(hub.url);
    const r = await refusedUpgrade(wsUrl(hub.url, '/diag', connectionId));
    expect(r.status).toBe(404);
    await expectStillServes(witness);
  });

  it('a request without any id other than a WebSocket upgrade is refused with 400', async () => {
    const res = await fetch(`${hub.url}/diag`, { method: 'GET', signal: AbortSignal.timeout(5_000) });
    expect(res.status).toBe(400);
    expect(await res.text()).toMatch(/id/i);
    await expectStillServes(witness);
  });
});

describe('reused connection ids', () => {
  it('a second WebSocket on a connected id is refused with 409 and the first keeps working', async () => {
    const { token } = await negotiateToken(hub.url);
    const first = await RawClient.connect(hub.url, 'json', { id: token });
    const r = await refusedUpgrade(wsUrl(hub.url, '/diag', token));
    expect(r.status).toBe(409);
    expect(r.body).toMatch(/connection|id/i);
    const done = await first.invoke('Echo', ['first']);
    expect(done.result).toBe('first');
    await first.close();
    await expectStillServes(witness);
  });

  it('an id whose connection has ended cannot be used again', async () => {
    const { token } = await negotiateToken(hub.url);
    const first = await RawClient.connect(hub.url, 'json', { id: token });
    await first.close();
    const r = await refusedUpgrade(wsUrl(hub.url, '/diag', token));
    expect(r.status).toBe(404);
    await expectStillServes(witness);
  });
});
