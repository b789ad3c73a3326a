// The library API on its own: several hubs (a plain-object hub and a class hub) on one server,
// lifecycle hooks, per-connection items, and every send target.
import { createServer, type Server } from 'node:http';
import type { AddressInfo } from 'node:net';
import * as signalR from '@microsoft/signalr';
import express from 'express';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { Hub, HubError, SignalRServer, type CloseReason, type HubContext, type HubDefinition, type HubInvocationContext } from '../../src/signalr/index';
import { closed, nextCall, stopAll, until, within } from './helpers';

const events: string[] = [];

const objectHub: HubDefinition = {
  methods: {
    Whoami(this: HubInvocationContext) {
      return { id: this.context.connectionId, name: this.context.items.get('name') };
    },
    SetName(this: HubInvocationContext, name: string) {
      this.context.items.set('name', name);
    },
    ToOthers(this: HubInvocationContext, x: unknown) {
      this.clients.others.send('Got', [x]);
    },
    Join(this: HubInvocationContext, g: string) {
      this.groups.add(this.context.connectionId, g);
    },
    ToOthersInGroup(this: HubInvocationContext, g: string, x: unknown) {
      this.clients.othersInGroup(g).send('Got', [x]);
    },
    async Slow(this: HubInvocationContext, ms: number) {
      await new Promise((r) => setTimeout(r, ms));
      return 'slow done';
    },
  },
  onConnected(this: HubInvocationContext) {
    events.push(`a:connected:${this.context.transport}`);
    this.context.items.set('name', 'anon');
  },
  onDisconnected(this: HubInvocationContext, error: Error | undefined, reason: CloseReason) {
    events.push(`a:disconnected:${error ? 'error' : 'clean'}`);
    events.push(`a:reason:${reason.kind}:${reason.code}`);
  },
};

class CountingHub extends Hub {
  private readonly counts = new Map<string, number>();
  Increment(): number {
    const n = (this.counts.get(this.context.connectionId) ?? 0) + 1;
    this.counts.set(this.context.connectionId, n);
    return n;
  }
  Fail(): never {
    throw new HubError('counted out');
  }
  _hidden(): string {
    return 'not a hub method';
  }
  override async onConnected(): Promise<void> {
    // An async hook: messages that arrive meanwhile wait for it.
    await new Promise((r) => setTimeout(r, 50));
    this.counts.set(this.context.connectionId, 100);
    events.push('b:connected');
  }
  override onDisconnected(): void {
    events.push('b:disconnected');
  }
}

describe('SignalRServer with several hubs', () => {
  let httpServer: Server;
  let server: SignalRServer;
  let a: HubContext;
  let b: HubContext;
  let url: string;

  beforeAll(async () => {
    const app = express();
    httpServer = createServer(app);
    server = new SignalRServer(app, httpServer);
    a = server.mapHub('/a', objectHub);
    b = server.mapHub('/b/', new CountingHub());
    await new Promise<void>((r) => httpServer.listen(0, '127.0.0.1', r));
    url = `http://127.0.0.1:${(httpServer.address() as AddressInfo).port}`;
  });
  afterAll(async () => {
    await server.close();
    await new Promise<void>((r) => {
      httpServer.close(() => r());
      httpServer.closeAllConnections();
    });
  });

  const client = (path: string, auto = false) => {
    const builder = new signalR.HubConnectionBuilder().withUrl(url + path).configureLogging(signalR.LogLevel.None);
    if (auto) builder.withAutomaticReconnect([0, 50, 50, 50]);
    return builder.build();
  };

  it('refuses to map two hubs at one path', () => {
    expect(() => server.mapHub('/a', objectHub)).toThrow("A hub is already mapped at '/a'.");
    expect(() => server.mapHub('nopath', objectHub)).toThrow(/must start with '\//);
  });

  it('runs plain-object hub methods with the invocation context as this, and lifecycle hooks', async () => {
    const c = client('/a');
    await c.start();
    try {
      expect(events).toContain('a:connected:WebSockets');
      expect(await c.invoke('Whoami')).toEqual({ id: c.connectionId, name: 'anon' });
      await c.invoke('SetName', 'ada');
      expect(await c.invoke('Whoami')).toEqual({ id: c.connectionId, name: 'ada' });
      // Method names match case-insensitively when no exact match exists.
      expect(await c.invoke('whoami')).toEqual({ id: c.connectionId, name: 'ada' });
    } finally {
      await c.stop();
    }
    await until(() => events.includes('a:disconnected:clean'), 5000, 'onDisconnected');
    // The official client's stop() sends a Close message before closing the socket.
    expect(events).toContain('a:reason:clientClosed:1000');
  });

  it('runs class hub methods, hides _ methods, keeps instance state and waits for an async onConnected', async () => {
    const c = client('/b');
    await c.start();
    try {
      expect(await c.invoke('Increment')).toBe(101);
      expect(await c.invoke('Increment')).toBe(102);
      await expect(c.invoke('Fail')).rejects.toThrow('counted out');
      await expect(c.invoke('_hidden')).rejects.toThrow("Unknown hub method '_hidden'");
      await expect(c.invoke('onConnected')).rejects.toThrow("Unknown hub method 'onConnected'");
      expect(b.connectionIds()).toEqual([c.connectionId]);
      expect(a.connectionIds()).not.toContain(c.connectionId);
    } finally {
      await c.stop();
    }
    await until(() => events.includes('b:disconnected'), 5000, 'onDisconnected');
  });

  it('sends to others, others in a group, a client, several clients, groups and group-except', async () => {
    const cs = [client('/a'), client('/a'), client('/a')];
    await Promise.all(cs.map((c) => c.start()));
    const got = cs.map(() => [] as unknown[]);
    cs.forEach((c, i) => c.on('Got', (x) => got[i].push(x)));
    const ids = cs.map((c) => c.connectionId!);
    const sync = () => Promise.all(cs.map((c) => c.invoke('Whoami')));
    try {
      await cs[0].invoke('ToOthers', 'others');
      await sync();
      expect(got).toEqual([[], ['others'], ['others']]);

      await cs[0].invoke('Join', 'g');
      await cs[1].invoke('Join', 'g');
      await cs[0].invoke('ToOthersInGroup', 'g', 'group-others');
      await sync();
      expect(got[1]).toContain('group-others');
      expect(got[0]).not.toContain('group-others');
      expect(got[2]).not.toContain('group-others');

      a.clients.client(ids[2]).send('Got', ['one']);
      a.clients.clients([ids[0], ids[2], ids[2]]).send('Got', ['several']);
      a.groups.add(ids[2], 'h');
      a.groups.add(ids[1], 'h');
      a.clients.groups(['g', 'h']).send('Got', ['union']);
      a.clients.groupExcept('g', [ids[0]]).send('Got', ['g-except-0']);
      a.clients.allExcept([ids[1]]).send('Got', ['all-but-1']);
      a.groups.remove(ids[1], 'h');
      a.clients.group('h').send('Got', ['h-after-remove']);
      await sync();
      expect(got[0]).toEqual(['several', 'union', 'all-but-1']);
      expect(got[1].slice(2)).toEqual(['union', 'g-except-0']);
      expect(got[2].slice(1)).toEqual(['one', 'several', 'union', 'all-but-1', 'h-after-remove']);
    } finally {
      await stopAll(...cs);
    }
  });

  it('queues invocations behind the default limit of one, in order', async () => {
    const c = client('/a');
    await c.start();
    try {
      const order: string[] = [];
      const slow = c.invoke('Slow', 100).then(() => order.push('slow'));
      const fast = c.invoke('Whoami').then(() => order.push('fast'));
      await within(Promise.all([slow, fast]), 5000, 'both');
      expect(order).toEqual(['slow', 'fast']);
    } finally {
      await c.stop();
    }
  });

  it('closes with allowReconnect on shutdown, and without it on abort', async () => {
    const kicked = client('/a', true);
    await kicked.start();
    let reconnecting = false;
    kicked.onreconnecting(() => (reconnecting = true));
    const done = closed(kicked);
    a.abort(kicked.connectionId!, 'go away');
    expect((await done)?.message).toContain('go away');
    expect(reconnecting).toBe(false);

    // A separate server, so shutting it down leaves the shared one alone.
    const app = express();
    const http2 = createServer(app);
    const s2 = new SignalRServer(app, http2);
    s2.mapHub('/a', objectHub);
    await new Promise<void>((r) => http2.listen(0, '127.0.0.1', r));
    const c = new signalR.HubConnectionBuilder()
      .withUrl(`http://127.0.0.1:${(http2.address() as AddressInfo).port}/a`)
      .withAutomaticReconnect([0, 50, 50])
      .configureLogging(signalR.LogLevel.None)
      .build();
    await c.start();
    const reconnect = within(new Promise<Error | undefined>((r) => c.onreconnecting((e) => r(e))), 5000, 'onreconnecting');
    await s2.close();
    expect((await reconnect)?.message).toContain('Server is shutting down.');
    await c.stop();
    await new Promise<void>((r) => {
      http2.close(() => r());
      http2.closeAllConnections();
    });
  });

  it('sends a Broadcast-style message to all connections of one hub only', async () => {
    const ca = client('/a');
    const cb = client('/b');
    await Promise.all([ca.start(), cb.start()]);
    try {
      let bGot = 0;
      cb.on('Got', () => bGot++);
      const got = nextCall(ca, 'Got');
      a.clients.all.send('Got', ['to a']);
      expect(await got).toEqual(['to a']);
      await cb.invoke('Increment');
      expect(bGot).toBe(0);
    } finally {
      await stopAll(ca, cb);
    }
  });
});
