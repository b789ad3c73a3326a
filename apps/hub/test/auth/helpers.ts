// Shared pieces of the identity tests: a hub with identity settings on an ephemeral port (the CAM hub
// and /diag), tokens signed here with jose, raw negotiate calls, and the server-side principal.
import { randomBytes } from 'node:crypto';
import * as signalR from '@microsoft/signalr';
import { SignJWT, type JWTPayload } from 'jose';
import { within } from '@cam/testing';
import type { HubAuthOptions } from '../../src/auth/index';
import { principalFromUser, principalOf, type Principal } from '../../src/auth/index';
import { startHub, type RunningHub } from '../../src/server';
import type { HubEndpoint } from '../../src/signalr/endpoint';

export { until, within } from '@cam/testing';

export const SECRET = new Uint8Array(randomBytes(32));

export async function startAuthHub(auth: Partial<HubAuthOptions> = {}): Promise<RunningHub> {
  return startHub({
    port: 0,
    host: '127.0.0.1',
    diag: true,
    webRoot: '/nonexistent',
    auth: { secret: SECRET, anonymousRoles: ['pilot'], ...auth },
  });
}

export interface SignOptions {
  key?: Uint8Array | CryptoKey;
  alg?: string;
  kid?: string;
  /** Seconds from now; negative for an expired token. */
  expiresIn?: number | null;
  aud?: string | null;
  sub?: string | null;
  claims?: JWTPayload;
}

/** A token signed here (not by the hub's minting code), so the tests check the verifier independently. */
export async function sign(o: SignOptions = {}): Promise<string> {
  const now = Math.floor(Date.now() / 1000);
  const jwt = new SignJWT({ roles: ['pilot'], ...o.claims }).setProtectedHeader({ alg: o.alg ?? 'HS256', ...(o.kid ? { kid: o.kid } : {}) }).setIssuedAt(now - 5);
  if (o.sub !== null) jwt.setSubject(o.sub ?? 'alice');
  if (o.aud !== null) jwt.setAudience(o.aud ?? 'cam');
  if (o.expiresIn !== null) jwt.setExpirationTime(now + (o.expiresIn ?? 600));
  return jwt.sign(o.key ?? SECRET);
}

export async function negotiate(hub: RunningHub, init: { token?: string; query?: string; path?: string; origin?: string } = {}): Promise<Response> {
  const headers: Record<string, string> = {};
  if (init.token) headers.Authorization = `Bearer ${init.token}`;
  if (init.origin) headers.Origin = init.origin;
  return fetch(`${hub.url}${init.path ?? '/diag'}/negotiate?negotiateVersion=1${init.query ?? ''}`, { method: 'POST', headers });
}

export function endpoint(hub: RunningHub, path = '/diag'): HubEndpoint {
  return hub.signalr.hub(path) as HubEndpoint;
}

/** The principal the hub gave a connection, read as hub methods will read it. */
export function serverPrincipal(hub: RunningHub, connectionId: string, path = '/diag'): Principal {
  const conn = endpoint(hub, path).connections.get(connectionId);
  if (!conn) throw new Error(`no connection ${connectionId} on ${path}`);
  return principalOf(conn.context);
}

export type TransportName = 'WebSockets' | 'ServerSentEvents' | 'LongPolling';
export const TRANSPORTS: TransportName[] = ['WebSockets', 'ServerSentEvents', 'LongPolling'];

export function client(hub: RunningHub, transport: TransportName, token?: string, path = '/diag'): signalR.HubConnection {
  return new signalR.HubConnectionBuilder()
    .withUrl(`${hub.url}${path}`, { transport: signalR.HttpTransportType[transport], ...(token ? { accessTokenFactory: () => token } : {}) })
    .configureLogging(signalR.LogLevel.None)
    .build();
}

export async function connected(hub: RunningHub, transport: TransportName, token?: string, path = '/diag'): Promise<signalR.HubConnection> {
  const c = client(hub, transport, token, path);
  await within(c.start(), 5000, `start over ${transport}`);
  return c;
}

/** The principal of a negotiated connection, by its connection token (before any handshake). */
export function principalByToken(hub: RunningHub, connectionToken: string, path = '/diag'): Principal | undefined {
  return principalFromUser(endpoint(hub, path).byToken.get(connectionToken)?.user);
}
