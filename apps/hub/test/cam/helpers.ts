// Shared pieces of the CAM hub tests: a hub on an ephemeral port, connected clients, bounded
// waits for events, sample messages, a TCP proxy that can cut sockets, and a raw SignalR socket.
import { randomBytes } from 'node:crypto';
import net from 'node:net';
import WebSocket from 'ws';
import { CamClient, type CamClientOptions } from '@cam/client';
import { ROLES, type AgentAnnouncement, type AgentState, type ClientMethodName, type HubMethodName, type OwnerKind, type TopicName, type TopicPayload } from '@cam/protocol';
import { until, within } from '@cam/testing';
import { startHub, type RunningHub, type StartHubOptions } from '../../src/server';

// The bounded waits are the repository's shared ones.
export { until, within } from '@cam/testing';

/**
 * A hub on an ephemeral loopback port. Unless the test sets `auth`, anonymous connections hold every
 * role, so tests of other concerns can say Hello as a worker or service without a token; the role
 * checks have their own suite (test/adversarial).
 */
export async function startCamHub(options: StartHubOptions = {}): Promise<RunningHub> {
  return startHub({ port: 0, host: '127.0.0.1', auth: { secret: randomBytes(32), anonymousRoles: ROLES }, ...options });
}

/** hub url -> ownerId -> the ownerToken of its last Welcome, presented again by later connects (as an app that keeps it would). */
const ownerTokens = new Map<string, Map<string, string>>();

export function hubUrl(hub: { url: string }): string {
  return `${hub.url}/hub`;
}

export async function connect(
  hub: { url: string },
  ownerId: string,
  ownerKind: OwnerKind = 'tab',
  extra: Partial<CamClientOptions> = {},
): Promise<CamClient> {
  let tokens = ownerTokens.get(hub.url);
  if (!tokens) ownerTokens.set(hub.url, (tokens = new Map()));
  const kept = tokens;
  const ownerToken = kept.get(ownerId);
  return CamClient.connect({
    url: hubUrl(hub),
    ownerId,
    ownerKind,
    logLevel: 'none',
    ...(ownerToken !== undefined ? { ownerToken } : {}),
    onOwnerToken: (token) => kept.set(ownerId, token),
    ...extra,
  });
}

/** The next message of `topic` that matches, within `ms`. */
export function nextEvent<T extends TopicName>(
  client: CamClient,
  topic: T,
  match: (payload: TopicPayload<T>) => boolean = () => true,
  ms = 5_000,
): Promise<TopicPayload<T>> {
  let off = () => {};
  const got = new Promise<TopicPayload<T>>((resolve) => {
    off = client.on(topic, (payload) => {
      if (match(payload)) resolve(payload);
    });
  });
  return within(got, ms, `${topic}`).finally(() => off());
}

/** Collects every message of `topic` a client gets. */
export function collect<T extends TopicName>(client: CamClient, topic: T): TopicPayload<T>[] {
  const out: TopicPayload<T>[] = [];
  client.on(topic, (payload) => out.push(payload));
  return out;
}

export function state(id: string, seq: number, position: [number, number, number] = [seq, 0, 50]): AgentState {
  return { id, seq, t: seq * 0.1, position, velocity: [1, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
}

export function announcement(id: string, ownerId: string, ownerKind: OwnerKind = 'tab'): AgentAnnouncement {
  return { id, type: 'quadrotor', ownerId, ownerKind, name: `Agent ${id}`, state: state(id, 0) };
}

/** A TCP proxy in front of the hub: `cut()` destroys every proxied socket, as a network loss would. */
export class TcpProxy {
  private readonly sockets = new Set<net.Socket>();
  private server!: net.Server;
  port = 0;

  static async start(targetPort: number): Promise<TcpProxy> {
    const proxy = new TcpProxy();
    proxy.server = net.createServer((inbound) => {
      const outbound = net.connect(targetPort, '127.0.0.1');
      for (const s of [inbound, outbound]) {
        proxy.sockets.add(s);
        s.on('error', () => undefined);
        s.on('close', () => proxy.sockets.delete(s));
      }
      inbound.pipe(outbound).pipe(inbound);
      inbound.on('close', () => outbound.destroy());
      outbound.on('close', () => inbound.destroy());
    });
    await new Promise<void>((resolve) => proxy.server.listen(0, '127.0.0.1', resolve));
    proxy.port = (proxy.server.address() as net.AddressInfo).port;
    return proxy;
  }

  get url(): string {
    return `http://127.0.0.1:${this.port}`;
  }

  cut(): void {
    for (const s of this.sockets) s.destroy();
    this.sockets.clear();
  }

  async close(): Promise<void> {
    this.cut();
    await new Promise<void>((resolve) => this.server.close(() => resolve()));
  }
}

const RS = '\u001e';

interface RawMessage {
  type: number;
  target?: string;
  arguments?: unknown[];
  invocationId?: string;
  error?: string;
  result?: unknown;
}

/** A SignalR JSON client on a bare WebSocket, so a test can stop reading its socket. */
export class RawCamSocket {
  readonly received: RawMessage[] = [];
  private nextId = 1;
  private waiters = new Map<string, (m: RawMessage) => void>();
  private buffer = '';

  private constructor(private readonly ws: WebSocket) {
    ws.on('message', (data) => {
      this.buffer += data.toString();
      let end: number;
      while ((end = this.buffer.indexOf(RS)) >= 0) {
        const text = this.buffer.slice(0, end);
        this.buffer = this.buffer.slice(end + 1);
        const m = JSON.parse(text) as RawMessage;
        if (m.type === 3 && m.invocationId) this.waiters.get(m.invocationId)?.(m);
        else if (m.type === 1) this.received.push(m);
      }
    });
  }

  static async open(hub: { url: string }): Promise<RawCamSocket> {
    const res = await fetch(`${hubUrl(hub)}/negotiate?negotiateVersion=1`, { method: 'POST' });
    const negotiation = (await res.json()) as { connectionToken: string };
    const ws = new WebSocket(`${hubUrl(hub).replace('http', 'ws')}?id=${negotiation.connectionToken}`);
    await within(new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject)), 5_000, 'raw socket open');
    const handshake = new Promise<void>((resolve) => ws.once('message', () => resolve()));
    ws.send(JSON.stringify({ protocol: 'json', version: 1 }) + RS);
    await within(handshake, 5_000, 'handshake reply');
    return new RawCamSocket(ws);
  }

  /** Invokes a hub method and waits for its completion. Arguments are left unchecked: tests send bad ones on purpose. */
  async invoke(target: HubMethodName, ...args: unknown[]): Promise<RawMessage> {
    const invocationId = String(this.nextId++);
    const done = new Promise<RawMessage>((resolve) => this.waiters.set(invocationId, resolve));
    this.ws.send(JSON.stringify({ type: 1, invocationId, target, arguments: args }) + RS);
    return within(done, 5_000, `completion of ${target}`);
  }

  /** A non-blocking invocation: no invocation id, so the hub sends no completion. */
  send(target: HubMethodName, ...args: unknown[]): void {
    this.ws.send(JSON.stringify({ type: 1, target, arguments: args }) + RS);
  }

  /** Sends any invocation, for a name outside the protocol on purpose. */
  sendRaw(message: { type: 1; target: string; arguments: unknown[]; invocationId?: string }): void {
    this.ws.send(JSON.stringify(message) + RS);
  }

  /** The completion of an invocation sent with sendRaw. */
  completion(invocationId: string): Promise<RawMessage> {
    const done = new Promise<RawMessage>((resolve) => this.waiters.set(invocationId, resolve));
    return within(done, 5_000, `completion ${invocationId}`);
  }

  /** Resolves with the client-method calls of `method` received so far once there are `count`, within 5 s. */
  async calls(method: ClientMethodName, count = 1): Promise<RawMessage[]> {
    const matching = () => this.received.filter((m) => m.target === method);
    await until(() => matching().length >= count, 5_000, `${count} ${method} call(s) on the raw socket`);
    return matching();
  }

  /** Stops reading: the kernel buffers fill and the hub's queue for this socket backs up. */
  pause(): void {
    (this.ws as unknown as { _socket: net.Socket })._socket.pause();
  }

  resume(): void {
    (this.ws as unknown as { _socket: net.Socket })._socket.resume();
  }

  close(): void {
    this.ws.terminate();
  }
}
