// Shared pieces of the SignalR conformance tests: a hub on an ephemeral port, official clients
// over each transport and protocol, and bounded waits.
import * as signalR from '@microsoft/signalr';
import { MessagePackHubProtocol } from '@microsoft/signalr-protocol-msgpack';
import { within } from '@cam/testing';
import { startHub, type RunningHub, type StartHubOptions } from '../../src/server';
import type { HubEndpoint } from '../../src/signalr/endpoint';

// The bounded waits are the repository's shared ones.
export { until, within } from '@cam/testing';

export type ProtocolName = 'json' | 'messagepack';

export interface Variant {
  transport: 'WebSockets' | 'ServerSentEvents' | 'LongPolling';
  protocol: ProtocolName;
}

/** Every transport with every hub protocol it can carry (Server-Sent Events are text only). */
export const MATRIX: Variant[] = [
  { transport: 'WebSockets', protocol: 'json' },
  { transport: 'WebSockets', protocol: 'messagepack' },
  { transport: 'ServerSentEvents', protocol: 'json' },
  { transport: 'LongPolling', protocol: 'json' },
  { transport: 'LongPolling', protocol: 'messagepack' },
];

export async function startDiag(signalr: StartHubOptions['signalr'] = {}): Promise<RunningHub> {
  return startHub({ port: 0, host: '127.0.0.1', diag: true, signalr, webRoot: '/nonexistent' });
}

/** The server-side endpoint of /diag, for assertions on server state. */
export function diagEndpoint(hub: RunningHub): HubEndpoint {
  return hub.signalr.hub('/diag') as HubEndpoint;
}

export interface ClientOptions {
  variant?: Variant;
  http?: signalR.IHttpConnectionOptions;
  stateful?: boolean;
  serverTimeoutMs?: number;
  keepAliveMs?: number;
  path?: string;
}

export function buildClient(hub: RunningHub, o: ClientOptions = {}): signalR.HubConnection {
  const v = o.variant ?? { transport: 'WebSockets', protocol: 'json' };
  const b = new signalR.HubConnectionBuilder()
    .withUrl(hub.url + (o.path ?? '/diag'), { transport: signalR.HttpTransportType[v.transport], ...o.http })
    .configureLogging(signalR.LogLevel.None);
  if (v.protocol === 'messagepack') b.withHubProtocol(new MessagePackHubProtocol());
  if (o.stateful) b.withStatefulReconnect();
  if (o.serverTimeoutMs) b.withServerTimeout(o.serverTimeoutMs);
  if (o.keepAliveMs) b.withKeepAliveInterval(o.keepAliveMs);
  return b.build();
}

export async function connect(hub: RunningHub, o: ClientOptions = {}): Promise<signalR.HubConnection> {
  const c = buildClient(hub, o);
  await within(c.start(), 5000, 'start');
  return c;
}

/** The next call of client method `name`, as its argument list. */
export function nextCall(c: signalR.HubConnection, name: string, ms = 5000): Promise<unknown[]> {
  return within(
    new Promise<unknown[]>((resolve) => {
      const handler = (...args: unknown[]) => {
        c.off(name, handler);
        resolve(args);
      };
      c.on(name, handler);
    }),
    ms,
    `client method ${name}`,
  );
}

/** Resolves with the error the connection closed with. */
export function closed(c: signalR.HubConnection, ms = 5000): Promise<Error | undefined> {
  return within(new Promise<Error | undefined>((resolve) => c.onclose((e) => resolve(e))), ms, 'onclose');
}

export async function stopAll(...cs: (signalR.HubConnection | undefined)[]): Promise<void> {
  await Promise.all(cs.map((c) => c?.stop().catch(() => undefined)));
}

/** Collects a server stream until it completes. */
export function collect(c: signalR.HubConnection, method: string, ...args: unknown[]): Promise<unknown[]> {
  const items: unknown[] = [];
  return within(
    new Promise<unknown[]>((resolve, reject) => {
      c.stream(method, ...args).subscribe({ next: (x) => items.push(x), complete: () => resolve(items), error: reject });
    }),
    10_000,
    `stream ${method}`,
  );
}
