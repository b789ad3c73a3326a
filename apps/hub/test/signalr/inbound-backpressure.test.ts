// Inbound backpressure: a client that pipelines invocations faster than they run makes the server
// stop reading its socket (so the backlog waits in the client's socket, not decoded in the server's
// memory), instead of queueing every message until maxQueuedMessages closes the connection. The
// official client over WebSockets, JSON and MessagePack; a client result still gets through.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import type { HubEndpoint } from '../../src/signalr/endpoint';
import type { HubInvocationContext } from '../../src/signalr/types';
import { MATRIX, connect, startDiag, stopAll, until, within } from './helpers';

const QUEUE_LIMIT = 16;
const PIPELINED = 200;
/** Big enough that one socket read (64 KiB) holds only a few of them. */
const PAYLOAD = 'x'.repeat(12_000);

describe.each(MATRIX.filter((v) => v.transport === 'WebSockets'))('inbound backpressure over $transport/$protocol', (variant) => {
  let hub: RunningHub;
  let open: () => void = () => undefined;
  let gate: Promise<void> = Promise.resolve();
  let taken: number[] = [];
  let caller = '';

  beforeAll(async () => {
    hub = await startDiag({ maxQueuedMessages: QUEUE_LIMIT });
    hub.signalr.mapHub('/gated', {
      methods: {
        Gate(this: HubInvocationContext) {
          caller = this.context.connectionId;
          return gate;
        },
        Take(i: unknown, text: unknown) {
          taken.push(i as number);
          return (text as string).length;
        },
        async AskWhileBusy(this: HubInvocationContext) {
          return this.clients.caller.invoke('Answer', []);
        },
      },
    });
  });
  afterAll(async () => {
    await hub.close();
  });

  const serverConnection = () => (hub.signalr.hub('/gated') as HubEndpoint).connections.get(caller);

  it('stops reading a client that pipelines past the queue limit, then runs every call in order', async () => {
    taken = [];
    gate = new Promise<void>((resolve) => (open = resolve));
    const c = await connect(hub, { variant, path: '/gated' });
    try {
      const gated = c.invoke('Gate');
      // One frame each (the client joins messages queued while a send is under way into one frame,
      // and no server can stop reading inside a frame).
      for (let i = 0; i < PIPELINED; i++) await c.send('Take', i, PAYLOAD);
      // More than QUEUE_LIMIT calls wait: the server stopped reading rather than closing the connection.
      await until(() => serverConnection()?.readingPaused, 10_000, 'the server stops reading the client');
      expect(taken).toEqual([]);
      open();
      await within(gated, 10_000, 'the gated call');
      await until(() => taken.length === PIPELINED, 30_000, 'every pipelined call ran');
      expect(taken).toEqual(Array.from({ length: PIPELINED }, (_, i) => i));
      expect(serverConnection()?.readingPaused).toBe(false);
      expect(await c.invoke('Take', -1, 'after')).toBe(5);
      expect(c.state).toBe('Connected');
    } finally {
      await stopAll(c);
    }
  });

  it('keeps reading while a call waits for a client result, so the answer arrives', async () => {
    const c = await connect(hub, { variant, path: '/gated' });
    let answer: ((v: string) => void) | undefined;
    c.on('Answer', () => new Promise<string>((resolve) => (answer = resolve)));
    try {
      const asked = c.invoke('AskWhileBusy');
      // A few calls queue behind it (fewer than the limit): reading goes on for the answer.
      const calls = Array.from({ length: 6 }, (_, i) => c.invoke('Take', i, 'small'));
      const reply = await until(() => answer, 10_000, 'the client is asked');
      reply('yes');
      expect(await within(asked, 10_000, 'the client result')).toBe('yes');
      expect(await within(Promise.all(calls), 10_000, 'the queued calls')).toEqual([5, 5, 5, 5, 5, 5]);
    } finally {
      await stopAll(c);
    }
  });
});
