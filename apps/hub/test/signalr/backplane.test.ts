// The Redis backplane: the /diag conformance cases whose clients sit on two hub servers (ports of
// their own, one Redis), over WebSockets with JSON and MessagePack, plus its failure rules: an
// unknown connection's client result fails at once, a SIGKILLed process fails the calls waiting on
// it, a missing acknowledgement fails a group change, and a Redis restart is survived.
import { spawn, type ChildProcess } from 'node:child_process';
import { randomBytes } from 'node:crypto';
import { createInterface } from 'node:readline';
import { fileURLToPath } from 'node:url';
import * as signalR from '@microsoft/signalr';
import { createClient } from 'redis';
import { startRedis, type TestRedis } from '@cam/testing';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { startHub, type RunningHub } from '../../src/server';
import { RedisBackplane } from '../../src/signalr/backplane';
import type { BackplaneStatus } from '../../src/signalr/backplane';
import { connectInMemory } from '../../src/signalr/transports/memory';
// A started client is reachable from every process at once: the handshake answer waits for its
// channel's subscription (no warm-up call before cross-process sends in these tests).
import { connect, diagEndpoint, nextCall, stopAll, until, within, type Variant } from './helpers';

const VARIANTS: Variant[] = [
  { transport: 'WebSockets', protocol: 'json' },
  { transport: 'WebSockets', protocol: 'messagepack' },
];

const SECRET = randomBytes(32);
let redis: TestRedis;
let bpA: RedisBackplane;
let bpB: RedisBackplane;
let hubA: RunningHub;
let hubB: RunningHub;

function start(backplane: RedisBackplane): Promise<RunningHub> {
  // One key for both, so a token minted by either is valid on both (users across processes).
  return startHub({
    port: 0,
    host: '127.0.0.1',
    diag: true,
    signalr: { backplane },
    webRoot: '/nonexistent',
    auth: { secret: SECRET, anonymousRoles: ['pilot'] },
  });
}

beforeAll(async () => {
  redis = await startRedis();
  bpA = new RedisBackplane({ url: redis.url, livenessIntervalMs: 200, groupAckTimeoutMs: 500 });
  bpB = new RedisBackplane({ url: redis.url, livenessIntervalMs: 200, groupAckTimeoutMs: 500 });
  await Promise.all([bpA.ready, bpB.ready]);
  [hubA, hubB] = await Promise.all([start(bpA), start(bpB)]);
});

afterAll(async () => {
  await Promise.all([hubA?.close(), hubB?.close()]);
  await Promise.all([bpA?.close(), bpB?.close()]);
  await redis?.stop();
});

/** Records every call of some client methods on a connection. */
function record(c: signalR.HubConnection, ...methods: string[]): unknown[][] {
  const seen: unknown[][] = [];
  for (const m of methods) c.on(m, (...args: unknown[]) => seen.push([m, ...args]));
  return seen;
}

let flushes = 0;
/**
 * Waits until everything published before it reached every client: a marker from each server to
 * everyone, so it crosses Redis towards both sides behind whatever was published earlier (pub/sub
 * keeps order per publisher). A duplicate would have arrived before the markers.
 */
async function flush(...cs: signalR.HubConnection[]): Promise<void> {
  const n = ++flushes;
  const got = cs.map(
    (c) =>
      new Promise<void>((resolve) => {
        let count = 0;
        const h = (k: number) => {
          if (k === n && ++count === 2) {
            c.off('Flush', h);
            resolve();
          }
        };
        c.on('Flush', h);
      }),
  );
  hubA.signalr.hub('/diag')!.clients.all.send('Flush', [n]);
  hubB.signalr.hub('/diag')!.clients.all.send('Flush', [n]);
  await within(Promise.all(got), 5000, 'flush markers');
}

describe.each(VARIANTS)('/diag on two processes over $transport with $protocol', (variant) => {
  it('Broadcast from one process reaches every client of both, each exactly once', async () => {
    const cs = await Promise.all([connect(hubA, { variant }), connect(hubA, { variant }), connect(hubB, { variant }), connect(hubB, { variant })]);
    const seen = cs.map((c) => record(c, 'Broadcast'));
    try {
      await cs[0].invoke('Broadcast', { n: 1 });
      await cs[3].invoke('Broadcast', { n: 2 });
      await flush(...cs);
      // Each exactly once. No order across the two origins: a client on B may get B's own n: 2 before
      // n: 1 has crossed Redis from A (order holds per publishing process only).
      const byN = (s: unknown[][]) => [...s].sort((x, y) => (x[1] as { n: number }).n - (y[1] as { n: number }).n);
      for (const s of seen) expect(byN(s)).toEqual([['Broadcast', { n: 1 }], ['Broadcast', { n: 2 }]]);
    } finally {
      await stopAll(...cs);
    }
  });

  it('SendToGroup reaches members on both processes only, and LeaveGroup on either side stops it', async () => {
    const [a, b, outsider] = await Promise.all([connect(hubA, { variant }), connect(hubB, { variant }), connect(hubB, { variant })]);
    const group = `g-${variant.protocol}`;
    const [sa, sb, so] = [a, b, outsider].map((c) => record(c, 'GroupMessage'));
    try {
      await a.invoke('JoinGroup', group);
      await b.invoke('JoinGroup', group);
      await outsider.invoke('SendToGroup', group, { v: 1 });
      await flush(a, b, outsider);
      expect(sa).toEqual([['GroupMessage', group, { v: 1 }]]);
      expect(sb).toEqual([['GroupMessage', group, { v: 1 }]]);
      expect(so).toEqual([]);

      await b.invoke('LeaveGroup', group);
      await a.invoke('SendToGroup', group, { v: 2 });
      await outsider.invoke('SendToGroup', group, { v: 3 });
      await flush(a, b, outsider);
      expect(sa).toEqual([['GroupMessage', group, { v: 1 }], ['GroupMessage', group, { v: 2 }], ['GroupMessage', group, { v: 3 }]]);
      expect(sb).toEqual([['GroupMessage', group, { v: 1 }]]);
      expect(so).toEqual([]);
    } finally {
      await stopAll(a, b, outsider);
    }
  });

  it('every send target of HubContext reaches the connections of the other process', async () => {
    const tokens = await Promise.all(['ana', 'ana', 'bo', 'cy'].map((sub) => hubA.mintToken(sub, ['pilot'], 600)));
    const http = (i: number): signalR.IHttpConnectionOptions => ({ accessTokenFactory: () => tokens[i] });
    // a1, a2 on A; b1 (ana), b2 (bo), b3 (cy) on B.
    const a1 = await connect(hubA, { variant, http: http(0) });
    const a2 = await connect(hubA, { variant, http: http(2) });
    const b1 = await connect(hubB, { variant, http: http(1) });
    const b2 = await connect(hubB, { variant, http: http(2) });
    const b3 = await connect(hubB, { variant, http: http(3) });
    const all = [a1, a2, b1, b2, b3];
    const seen = new Map(all.map((c) => [c, record(c, 'M')]));
    const ctx = hubA.signalr.hub('/diag')!;
    const id = (c: signalR.HubConnection) => c.connectionId!;
    try {
      await ctx.groups.add(id(b1), 'red'); // a connection on B, added from A: acknowledged
      await ctx.groups.add(id(a1), 'red');
      await ctx.groups.add(id(b2), 'blue');
      ctx.clients.all.send('M', ['all']);
      ctx.clients.allExcept([id(a1), id(b2)]).send('M', ['allExcept']);
      ctx.clients.client(id(b3)).send('M', ['client']);
      ctx.clients.clients([id(b1), id(a2), id(b3)]).send('M', ['clients']);
      ctx.clients.group('red').send('M', ['group']);
      ctx.clients.groups(['red', 'blue']).send('M', ['groups']);
      ctx.clients.groupExcept('red', [id(b1)]).send('M', ['groupExcept']);
      ctx.clients.user('ana').send('M', ['user']);
      ctx.clients.users(['bo', 'cy']).send('M', ['users']);
      await ctx.groups.remove(id(b1), 'red');
      ctx.clients.group('red').send('M', ['group after remove']);
      await flush(...all);
      const got = (c: signalR.HubConnection) => seen.get(c)!.map((x) => x[1]);
      expect(got(a1)).toEqual(['all', 'group', 'groups', 'groupExcept', 'user', 'group after remove']);
      expect(got(a2)).toEqual(['all', 'allExcept', 'clients', 'users']);
      expect(got(b1)).toEqual(['all', 'allExcept', 'clients', 'group', 'groups', 'user']);
      expect(got(b2)).toEqual(['all', 'groups', 'users']);
      expect(got(b3)).toEqual(['all', 'allExcept', 'client', 'clients', 'users']);
    } finally {
      await stopAll(...all);
    }
  });

  it('client results from a connection on the other process, and its errors', async () => {
    const c = await connect(hubB, { variant });
    try {
      c.on('Ask', (x: { q: number }) => ({ answer: x.q * 2 }));
      const ctx = hubA.signalr.hub('/diag')!;
      expect(await ctx.clients.client(c.connectionId!).invoke('Ask', [{ q: 21 }])).toEqual({ answer: 42 });
      c.off('Ask');
      c.on('Ask', () => {
        throw new Error('no answer today');
      });
      await expect(ctx.clients.client(c.connectionId!).invoke('Ask', [1])).rejects.toThrow('no answer today');
      // The caller's own client results stay local (AskClient asks the caller).
      c.off('Ask');
      c.on('Ask', (x: number) => x + 1);
      expect(await c.invoke('AskClient', 41)).toBe(42);
    } finally {
      await stopAll(c);
    }
  });
});

describe('failure rules', () => {
  it("an unknown connection's client result fails at once", async () => {
    const ctx = hubA.signalr.hub('/diag')!;
    const t0 = Date.now();
    await expect(ctx.clients.client('no-such-connection').invoke('Ask', [1], { timeoutMs: 30_000 })).rejects.toThrow(
      "Connection 'no-such-connection' is not connected.",
    );
    // "At once": one Redis round trip, nowhere near the 30 s timeout nor a liveness interval pair.
    expect(Date.now() - t0).toBeLessThan(2000);
    // A group change for an unknown connection is ignored, as in-process.
    await ctx.groups.add('no-such-connection', 'g');
  });

  it('a group change that nobody acknowledges fails naming groupAckTimeoutMs; a client result there times out', async () => {
    // A listener on a connection's channel that never answers (a process that hangs).
    const mute = createClient({ url: redis.url });
    await mute.connect();
    await mute.subscribe('signalr:/diag:conn:mute', () => undefined);
    try {
      const ctx = hubA.signalr.hub('/diag')!;
      await expect(ctx.groups.add('mute', 'g')).rejects.toThrow(
        "No acknowledgement within 500 ms for adding connection 'mute' to group 'g' (groupAckTimeoutMs).",
      );
      await expect(ctx.clients.client('mute').invoke('Ask', [1], { timeoutMs: 300 })).rejects.toThrow("The client did not answer 'Ask' within 300 ms.");
    } finally {
      await mute.close();
    }
  });

  it('coalesce keys keep working for local receivers of sends from another process', async () => {
    const endpoint = diagEndpoint(hubB);
    const link = await connectInMemory(endpoint);
    const frames: string[] = [];
    link.bindClient({ data: (bytes) => frames.push(bytes.toString()), ended: () => undefined });
    link.clientWrite(Buffer.from('{"protocol":"json","version":1}\u001e'));
    link.deliverToServer();
    await until(() => endpoint.connections.has(link.connectionId), 5000, 'the in-memory connection');
    link.deliverToClient();
    frames.length = 0;
    link.block(); // a full socket: what is sent now waits in the connection's queue
    const received = bpB.stats().received;
    const ctx = hubA.signalr.hub('/diag')!;
    for (let i = 1; i <= 5; i++) ctx.clients.client(link.connectionId).send('State', [i], { coalesceKey: 'pos' });
    await until(() => bpB.stats().received >= received + 5, 5000, 'five sends through Redis');
    link.unblock();
    link.deliverToClient();
    const states = frames.join('').split('\u001e').filter((f) => f.includes('"State"'));
    expect(states.map((f) => (JSON.parse(f) as { arguments: number[] }).arguments)).toEqual([[5]]);
    link.clientClose();
    link.deliverToServer();
  });

  it('a SIGKILLed process fails a client result waiting on it within a bound', async () => {
    const child = await startChild(redis.url);
    try {
      const c = await connect(child.hub, {});
      let gotAsk!: () => void;
      const asked = within(new Promise<void>((resolve) => (gotAsk = resolve)), 5000, 'the invocation on the client');
      c.on('Ask', () => {
        gotAsk();
        return new Promise(() => undefined); // never answers
      });
      const ctx = hubA.signalr.hub('/diag')!;
      const call = ctx.clients.client(c.connectionId!).invoke('Ask', [1], { timeoutMs: 60_000 });
      call.catch(() => undefined);
      await asked; // the client got the invocation: the call is in flight on the other process
      const t0 = Date.now();
      child.proc.kill('SIGKILL');
      await expect(within(call, 10_000, 'the failed call')).rejects.toThrow(/Connection '.*' is gone/);
      // Two liveness intervals of 200 ms, plus the load of the machine: far from the 60 s timeout.
      expect(Date.now() - t0).toBeLessThan(5000);
      await c.stop().catch(() => undefined);
    } finally {
      child.proc.kill('SIGKILL');
    }
  });

  it('survives a Redis restart: local traffic goes on, remote sends are dropped and counted, then flow again', async () => {
    const a = await connect(hubA);
    const b = await connect(hubB);
    const statuses: BackplaneStatus[] = [];
    const off = bpA.onStatus((s) => statuses.push(s));
    try {
      await redis.kill();
      await until(() => !bpA.up && !bpB.up, 5000, 'both backplanes see Redis gone');
      const dropped = bpA.stats().dropped;
      const seenA = nextCall(a, 'Broadcast');
      await a.invoke('Broadcast', 'while down');
      expect(await seenA).toEqual(['while down']); // local delivery does not need Redis
      expect(bpA.stats().dropped).toBe(dropped + 1);
      expect(await a.invoke('Echo', 'alive')).toBe('alive');
      // A remote client result cannot be made: it fails at once, saying why.
      await expect(hubA.signalr.hub('/diag')!.clients.client(b.connectionId!).invoke('Ask', [1])).rejects.toThrow('no Redis connection');

      await redis.start();
      await until(() => bpA.up && bpB.up, 15_000, 'both backplanes reconnected');
      expect(statuses.map((s) => s.up)).toEqual([false, true]);
      // Resubscribed: B's connection channel and the all channel carry traffic again. The first
      // publish after the reconnect may race the resubscription, so wait for a delivery.
      await until(
        async () => {
          const got = nextCall(b, 'Broadcast', 300).then(
            (x) => x[0] === 'after restart',
            () => false,
          );
          hubA.signalr.hub('/diag')!.clients.all.send('Broadcast', ['after restart']);
          return got;
        },
        10_000,
        'a broadcast from A reaches B after the restart',
      );
      expect(bpA.stats().outages).toBeGreaterThanOrEqual(1);
    } finally {
      off();
      await stopAll(a, b);
    }
  });
});

const CHILD = fileURLToPath(new URL('./backplane-child.ts', import.meta.url));

async function startChild(redisUrl: string): Promise<{ proc: ChildProcess; hub: RunningHub }> {
  const proc = spawn(process.execPath, ['--import', 'tsx', CHILD], {
    env: { ...process.env, BACKPLANE_REDIS_URL: redisUrl },
    stdio: ['ignore', 'pipe', 'inherit'],
  });
  const lines = createInterface({ input: proc.stdout! });
  const url = await within(
    new Promise<string>((resolve, reject) => {
      lines.once('line', (line) => resolve((JSON.parse(line) as { url: string }).url));
      proc.once('exit', (code) => reject(new Error(`the child hub exited with ${code}`)));
    }),
    20_000,
    'the child hub',
  );
  // `connect` only reads `url` of a RunningHub.
  return { proc, hub: { url } as RunningHub };
}
