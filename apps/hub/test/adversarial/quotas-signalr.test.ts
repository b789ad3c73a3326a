// Attacks on the SignalR layer's bounds, against a real hub over real sockets: a reader that stops
// while pipelining snapshots (one snapshot in flight per connection), the official client pipelining
// snapshots on both protocols, a flood of negotiates, a pipeliner of snapshots on a large world. Each
// with a bystander (another principal) whose round trip is asserted loosely.
import net from 'node:net';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket from 'ws';
import * as signalR from '@microsoft/signalr';
import { MessagePackHubProtocol } from '@microsoft/signalr-protocol-msgpack';
import { PROTOCOL_VERSION } from '@cam/protocol';
import type { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { announcement, connect, hubUrl, startCamHub, until, within } from '../cam/helpers';

const RS = '\u001e';

async function roundTrip(client: CamClient): Promise<number> {
  const start = performance.now();
  await client.hubTime();
  return performance.now() - start;
}

/** A raw JSON SignalR socket that said Hello; `pause()` stops reading it. */
async function rawSocket(hub: RunningHub, ownerId: string): Promise<{ ws: WebSocket; frames: string[]; closed: Promise<void>; send(m: object): void; pause(): void }> {
  const negotiate = (await (await fetch(`${hubUrl(hub)}/negotiate?negotiateVersion=1`, { method: 'POST' })).json()) as { connectionToken: string };
  const ws = new WebSocket(`${hubUrl(hub).replace('http', 'ws')}?id=${negotiate.connectionToken}`);
  await within(new Promise((resolve, reject) => ws.once('open', resolve).once('error', reject)), 5_000, 'socket open');
  const frames: string[] = [];
  let buffer = '';
  ws.on('message', (data) => {
    buffer += data.toString();
    const parts = buffer.split(RS);
    buffer = parts.pop()!;
    // Keep only the small frames (the completions of Hello, Close): snapshots are large.
    for (const p of parts) if (p.length < 4_000) frames.push(p);
  });
  const closed = new Promise<void>((resolve) => ws.once('close', () => resolve()));
  const send = (m: object) => ws.send(JSON.stringify(m) + RS);
  ws.send(JSON.stringify({ protocol: 'json', version: 1 }) + RS);
  send({ type: 1, invocationId: 'hello', target: 'Hello', arguments: [{ protocolVersion: 1, ownerId, ownerKind: 'external' }] });
  await until(() => frames.some((f) => f.includes('"invocationId":"hello"')), 5_000, 'Hello completion');
  return { ws, frames, closed, send, pause: () => (ws as unknown as { _socket: net.Socket })._socket.pause() };
}


/** The official client's options with its (untyped, documented) WebSocket constructor option. */
function webSocketOptions(ctor: new (url: string, protocols?: string | string[], options?: WebSocket.ClientOptions) => WebSocket): signalR.IHttpConnectionOptions {
  const options: signalR.IHttpConnectionOptions & { WebSocket: unknown } = { transport: signalR.HttpTransportType.WebSockets, WebSocket: ctor };
  return options;
}

describe('SignalR bounds against a real hub', () => {
  let hub: RunningHub;
  let bystander: CamClient;
  const refusals = async () =>
    Number(/cam_quota_refusals_total\{limit="snapshotsInFlightPerConnection"\} (\d+)/.exec(await (await fetch(`${hub.url}/metrics`)).text())?.[1] ?? 0);

  beforeAll(async () => {
    hub = await startCamHub({ signalr: { maxQueuedBytes: 4 * 1024 * 1024, maxPendingNegotiatesPerAddress: 20 } });
    const token = await hub.mintToken('bystander', ['pilot'], 600);
    bystander = await connect(hub, 'bystander-1', 'tab', { accessToken: () => token });
    // A large world: 5,000 agents (a snapshot of about 2 MB of JSON).
    const owner = await connect(hub, 'big-world', 'service');
    for (let i = 0; i < 5_000; i += 500) {
      await Promise.all(Array.from({ length: 500 }, (_, j) => owner.announce(announcement(`w-${i + j}`, 'big-world', 'service'))));
    }
  }, 120_000);

  afterAll(async () => {
    await bystander?.close();
    await hub?.close();
  });

  it('keeps one snapshot in flight for a client that stops reading while it pipelines 400; the rest are refused naming the limit; RSS stays bounded', async () => {
    const rssBefore = process.memoryUsage().rss;
    const attacker = await rawSocket(hub, 'stops-reading');
    attacker.pause();
    for (let i = 0; i < 400; i++) attacker.send({ type: 1, invocationId: `s${i}`, target: 'GetSnapshot', arguments: [] });
    // The socket is paused, so look at the hub's side: the refusals are counted as they happen.
    const start = await refusals();
    await until(async () => (await refusals()) - start >= 300, 30_000, 'most of the pipelined snapshots refused');
    const rssGrowth = process.memoryUsage().rss - rssBefore;
    console.log(`stops reading: hub RSS grew ${(rssGrowth / 1e6).toFixed(0)} MB`);
    expect(rssGrowth).toBeLessThan(200 * 1024 * 1024);
    expect(await roundTrip(bystander)).toBeLessThan(3_000);
    // Once it reads again it gets every answer: a few snapshots, the rest refusals naming the limit.
    (attacker.ws as unknown as { _socket: net.Socket })._socket.resume();
    await until(() => attacker.frames.filter((f) => f.includes('"invocationId":"s')).length >= 300, 30_000, 'the refusals read');
    const refused = attacker.frames.filter((f) => f.includes('"invocationId":"s') && f.includes('snapshot in flight'));
    expect(refused.length).toBeGreaterThanOrEqual(300);
    expect(refused[0]).toContain('GetSnapshot: quota: this connection already has a snapshot in flight; wait for its result before asking again (limit snapshotsInFlightPerConnection=1)');
    expect(attacker.ws.readyState).toBe(WebSocket.OPEN);
    attacker.ws.terminate();
  }, 60_000);

  for (const protocol of ['json', 'messagepack'] as const) {
    it(`refuses a second GetSnapshot of the official client (${protocol}) while its first is still unsent; calls one after another are never refused`, async () => {
      const sockets: WebSocket[] = [];
      class Pausable extends WebSocket {
        constructor(url: string, protocols?: string | string[], options?: WebSocket.ClientOptions) {
          super(url, protocols, options);
          sockets.push(this);
        }
      }
      const builder = new signalR.HubConnectionBuilder()
        .withUrl(hubUrl(hub), webSocketOptions(Pausable))
        .configureLogging(signalR.LogLevel.None);
      if (protocol === 'messagepack') builder.withHubProtocol(new MessagePackHubProtocol());
      const c = builder.build();
      await within(c.start(), 10_000, 'start');
      await c.invoke('Hello', { protocolVersion: PROTOCOL_VERSION, ownerId: `in-flight-${protocol}`, ownerKind: 'tab' });
      for (let i = 0; i < 3; i++) expect((await c.invoke('GetSnapshot')).agents.length).toBeGreaterThanOrEqual(5_000);
      const tcp = (sockets[0] as unknown as { _socket: net.Socket })._socket;
      tcp.pause();
      const calls = Array.from({ length: 30 }, () => c.invoke('GetSnapshot').then(() => 'ok', (e: Error) => e.message));
      // The client sends all 30 at once; answers wait in the paused socket until it reads again.
      const start = await refusals();
      await until(async () => (await refusals()) > start, 30_000, 'a GetSnapshot refused while the socket is paused');
      tcp.resume();
      const answers = await within(Promise.all(calls), 30_000, 'every answer');
      const refused = answers.filter((a) => a !== 'ok');
      expect(refused.length).toBeGreaterThan(0);
      expect(answers.length - refused.length).toBeGreaterThan(0);
      for (const message of refused) expect(message).toContain('snapshot in flight; wait for its result before asking again (limit snapshotsInFlightPerConnection=1)');
      expect(c.state).toBe(signalR.HubConnectionState.Connected);
      await c.stop();
    }, 60_000);
  }

  it("keeps a bystander's Time() round trip short while another client pipelines 60 GetSnapshot calls", async () => {
    const alone: number[] = [];
    for (let i = 0; i < 5; i++) alone.push(await roundTrip(bystander));
    const attacker = await rawSocket(hub, 'pipeliner');
    for (let i = 0; i < 60; i++) attacker.send({ type: 1, invocationId: `p${i}`, target: 'GetSnapshot', arguments: [] });
    const during: number[] = [];
    for (let i = 0; i < 10; i++) during.push(await roundTrip(bystander));
    attacker.ws.terminate();
    const worst = Math.max(...during);
    console.log(`bystander Time(): alone max ${Math.max(...alone).toFixed(1)} ms, during 60 pipelined snapshots max ${worst.toFixed(1)} ms`);
    // Loose: under the other developers' load on two cores; before, 60 snapshots held it for seconds.
    expect(worst).toBeLessThan(1_500);
  }, 60_000);

  it('refuses negotiates past maxPendingNegotiatesPerAddress with 429 naming the limit', async () => {
    const statuses: number[] = [];
    let refusal = '';
    for (let i = 0; i < 30; i++) {
      const res = await fetch(`${hubUrl(hub)}/negotiate?negotiateVersion=1`, { method: 'POST' });
      statuses.push(res.status);
      const body = await res.text();
      if (res.status === 429) refusal ||= body;
    }
    // Earlier tests' negotiated sockets have connected (not pending): 20 are accepted, then refused.
    expect(statuses.filter((s) => s === 200)).toHaveLength(20);
    expect(statuses.filter((s) => s === 429)).toHaveLength(10);
    expect(refusal).toMatch(/Too many pending negotiates from .*: 20 negotiated connections opened no transport yet \(maxPendingNegotiatesPerAddress=20\)/);
    expect(await roundTrip(bystander)).toBeLessThan(3_000);
  });
});
