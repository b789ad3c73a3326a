// Bearer tokens against a real hub with the official client: a good token connects with its
// principal on every transport (header and query); every bad token gets 401 at negotiate with the
// reason; a transport connect is authenticated again and must be the user that negotiated.
import { randomBytes } from 'node:crypto';
import { CamClient } from '@cam/client';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import type { RunningHub } from '../../src/server';
import { client, connected, negotiate, principalByToken, serverPrincipal, sign, startAuthHub, TRANSPORTS, within } from './helpers';

describe('bearer tokens', () => {
  let hub: RunningHub;
  beforeAll(async () => {
    hub = await startAuthHub();
  });
  afterAll(async () => {
    await hub.close();
  });

  it.each(TRANSPORTS)('a valid HS256 token connects over %s with its principal', async (transport) => {
    const token = await sign({ sub: `alice-${transport}`, claims: { roles: ['operator', 'pilot'] } });
    const c = await connected(hub, transport, token);
    try {
      const id = (await c.invoke('ConnectionId')) as string;
      expect(serverPrincipal(hub, id)).toEqual({ sub: `alice-${transport}`, roles: ['operator', 'pilot'], anonymous: false });
    } finally {
      await c.stop();
    }
  });

  it('the CAM hub stores the principal too, and @cam/client sends its accessToken', async () => {
    const token = await sign({ sub: 'tab-user', claims: { roles: ['viewer'] } });
    const c = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: 'tab-auth-1', ownerKind: 'tab', logLevel: 'none', reconnect: false, accessToken: () => token });
    try {
      const ids = hub.cam.context.connectionIds();
      expect(ids).toHaveLength(1);
      expect(serverPrincipal(hub, ids[0], '/hub')).toEqual({ sub: 'tab-user', roles: ['viewer'], anonymous: false });
    } finally {
      await c.close();
    }
  });

  const refusals: [string, () => Promise<string>, RegExp][] = [
    ['expired', () => sign({ expiresIn: -60 }), /has expired/],
    ['wrong audience', () => sign({ aud: 'not-cam' }), /audience is not 'cam'/],
    ['bad signature', () => sign({ key: new Uint8Array(randomBytes(32)) }), /signature does not verify/],
    ['unknown role', () => sign({ claims: { roles: ['pilot', 'admin', 'root'] } }), /unknown roles 'admin', 'root'/],
    ['no roles claim', () => sign({ claims: { roles: undefined } }), /no 'roles' claim/],
    ['no exp', () => sign({ expiresIn: null }), /exp.*missing|missing.*exp/i],
    ['no sub', () => sign({ sub: null }), /sub.*missing|missing.*sub/i],
    ['no audience', () => sign({ aud: null }), /aud/],
    ['a control character in sub', () => sign({ sub: 'a\nb' }), /sub claim: must not contain control characters/],
    ['malformed', async () => 'not.a.jwt', /malformed/],
    ['unsigned (alg none)', async () => `${Buffer.from('{"alg":"none"}').toString('base64url')}.${Buffer.from('{"sub":"x","roles":[],"aud":"cam","exp":9999999999}').toString('base64url')}.`, /malformed|not accepted/],
    ['asymmetric without a JWKS', () => signRs256(), /no JWKS file/],
  ];

  it.each(refusals)('%s: 401 at negotiate, with the reason in the body', async (_name, make, reason) => {
    const token = await make();
    const res = await negotiate(hub, { token });
    expect(res.status).toBe(401);
    expect(await res.text()).toMatch(reason);
    const viaQuery = await negotiate(hub, { query: `&access_token=${encodeURIComponent(token)}` });
    expect(viaQuery.status).toBe(401);
    // The official client fails to start: never a silent anonymous connection.
    const c = client(hub, 'WebSockets', token);
    await expect(within(c.start(), 5000, 'start')).rejects.toThrow(/401/);
    expect(hub.signalr.hub('/diag')!.connectionIds()).toHaveLength(0);
  });

  it('reads the token from the access_token query on WebSockets, Server-Sent Events and long polling', async () => {
    const token = await sign({ sub: 'query-user' });
    const q = `access_token=${encodeURIComponent(token)}`;
    // WebSockets, as a browser sends it (no header): negotiate and connect with the query only.
    const body = (await (await negotiate(hub, { query: `&${q}` })).json()) as { connectionToken: string; connectionId: string };
    const ws = new WebSocket(`${hub.url.replace('http', 'ws')}/diag?id=${body.connectionToken}&${q}`);
    await within(new Promise((r, j) => ws.once('open', r).once('error', j)), 5000, 'ws open');
    expect(principalByToken(hub, body.connectionToken)?.sub).toBe('query-user');
    ws.terminate();
    // Long polling's first poll with the query only.
    const lp = (await (await negotiate(hub, { query: `&${q}` })).json()) as { connectionToken: string; connectionId: string };
    const poll = await fetch(`${hub.url}/diag?id=${lp.connectionToken}&${q}`);
    expect(poll.status).toBe(200);
    expect(principalByToken(hub, lp.connectionToken)?.sub).toBe('query-user');
    await fetch(`${hub.url}/diag?id=${lp.connectionToken}&${q}`, { method: 'DELETE' });
    // Server-Sent Events: the official client always sends the query there (tested above with it);
    // here without any header, to be sure the query alone is enough.
    const sse = (await (await negotiate(hub, { query: `&${q}` })).json()) as { connectionToken: string; connectionId: string };
    const ac = new AbortController();
    const stream = await fetch(`${hub.url}/diag?id=${sse.connectionToken}&${q}`, { headers: { Accept: 'text/event-stream' }, signal: ac.signal });
    expect(stream.status).toBe(200);
    expect(principalByToken(hub, sse.connectionToken)?.sub).toBe('query-user');
    ac.abort();
  });

  it('authenticates every transport connect again: a bad token gets 401, another user 403', async () => {
    const alice = await sign({ sub: 'alice' });
    const mallory = await sign({ sub: 'mallory' });
    const expired = await sign({ sub: 'alice', expiresIn: -1 });
    for (const [token, status, text] of [
      [expired, 401, /has expired/],
      [mallory, 403, /another user/],
      [undefined, 403, /another user/],
    ] as const) {
      const body = (await (await negotiate(hub, { token: alice })).json()) as { connectionToken: string };
      const headers: Record<string, string> = token ? { Authorization: `Bearer ${token}` } : {};
      const poll = await fetch(`${hub.url}/diag?id=${body.connectionToken}`, { headers });
      expect(poll.status).toBe(status);
      expect(await poll.text()).toMatch(text);
      const sse = await fetch(`${hub.url}/diag?id=${body.connectionToken}`, { headers: { ...headers, Accept: 'text/event-stream' } });
      expect(sse.status).toBe(status);
      const refused = await new Promise<number>((resolve, reject) => {
        const ws = new WebSocket(`${hub.url.replace('http', 'ws')}/diag?id=${body.connectionToken}`, { headers });
        ws.once('unexpected-response', (_req, res) => resolve(res.statusCode ?? 0));
        ws.once('open', () => reject(new Error('the WebSocket opened')));
        ws.once('error', () => undefined);
      });
      expect(refused).toBe(status);
    }
  });
});

async function signRs256(): Promise<string> {
  const { generateKeyPair } = await import('jose');
  const { privateKey } = await generateKeyPair('RS256');
  return sign({ key: privateKey, alg: 'RS256' });
}
