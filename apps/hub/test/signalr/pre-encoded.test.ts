// Pre-encoded results: one value shared by many callers is encoded once per hub protocol and spliced
// into each caller's Completion, over every transport and protocol, with the official client. Receipts
// tell the hub method when its Completion left, or that it never will.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import { PreEncoded, withReceipt } from '../../src/signalr/pre-encoded';
import { jsonProtocol } from '../../src/signalr/protocols/json';
import { messagePackProtocol } from '../../src/signalr/protocols/messagepack';
import type { HubInvocationContext } from '../../src/signalr/types';
import { MATRIX, connect, startDiag, until } from './helpers';

describe('pre-encoded results', () => {
  let hub: RunningHub;
  /** Each encoding of the shared value reads its `probe` once (JSON.stringify and MessagePack alike). */
  let encodings = 0;
  let shared: PreEncoded;
  const receipts: boolean[] = [];
  const value = () => ({
    name: 'shared',
    items: Array.from({ length: 600 }, (_, i) => ({ i, text: `item ${i} ü`, xyz: [i, -i, i / 3] })), // more than one slice
    get probe() {
      encodings++;
      return 1;
    },
  });

  beforeAll(async () => {
    hub = await startDiag();
    shared = new PreEncoded(value());
    hub.signalr.mapHub('/shared', {
      methods: {
        Shared() {
          return shared;
        },
        WithReceipt(this: HubInvocationContext) {
          return withReceipt(shared, (sent) => receipts.push(sent));
        },
        Unencodable() {
          return withReceipt(new PreEncoded({ n: 10n }), (sent) => receipts.push(sent));
        },
      },
    });
  });

  afterAll(async () => {
    await hub?.close();
  });

  it('is encoded once per protocol for every caller of every transport, and decodes to the value', async () => {
    const expected = JSON.parse(JSON.stringify(value()));
    encodings = 0; // that stringify read a probe of its own
    for (const variant of MATRIX) {
      for (let caller = 0; caller < 2; caller++) {
        const c = await connect(hub, { variant, path: '/shared' });
        expect(await c.invoke('Shared'), `${variant.transport}/${variant.protocol}`).toEqual(expected);
        await c.stop();
      }
    }
    // JSON and MessagePack: two encodings for ten callers.
    expect(shared.encodings).toBe(2);
    expect(encodings).toBe(2);
  });

  it('splices a PreEncoded element of a shared value as its own bytes, encoded once per protocol for every value holding it', async () => {
    const inner = Array.from({ length: 300 }, (_, i) => new PreEncoded({ i, name: `agent ${i}` }));
    const outer = [new PreEncoded({ hubTime: 1, agents: inner }), new PreEncoded({ hubTime: 2, agents: inner.slice(0, 10) })];
    let next = 0;
    hub.signalr.mapHub('/nested', { methods: { Next: () => outer[next++ % 2] } });
    for (const variant of MATRIX.filter((v) => v.transport === 'WebSockets')) {
      const c = await connect(hub, { variant, path: '/nested' });
      next = 0;
      const [a, b] = [await c.invoke('Next'), await c.invoke('Next')];
      expect(a).toEqual({ hubTime: 1, agents: inner.map((e) => e.value) });
      expect(b).toEqual({ hubTime: 2, agents: inner.slice(0, 10).map((e) => e.value) });
      await c.stop();
    }
    for (const e of inner) expect(e.encodings).toBe(2);
  });

  it("reports its Completion sent, and one that could not be encoded as not sent (the caller gets the error)", async () => {
    const c = await connect(hub, { path: '/shared' });
    receipts.length = 0;
    await c.invoke('WithReceipt');
    expect(receipts).toEqual([true]);
    await expect(c.invoke('Unencodable')).rejects.toThrow(/could not be serialized as json/);
    expect(receipts).toEqual([true, false]);
    // Sent without an invocation id: no Completion will ever carry it.
    await c.send('WithReceipt');
    await until(() => receipts.length === 3, 5_000, 'the receipt of a send');
    expect(receipts[2]).toBe(false);
    await c.stop();
  });
});

describe('PreEncoded.whenEncoded', () => {
  it('resolves once the bytes of that protocol exist (prepared or encoded at once), or their encoding failed; not for another protocol', async () => {
    const shared = new PreEncoded({ items: Array.from({ length: 3_000 }, (_, i) => ({ i, text: `item ${i}` })) });
    const seen: string[] = [];
    const json = shared.whenEncoded('json').then(() => seen.push('json'));
    void shared.whenEncoded('json').then(() => seen.push('json again'));
    void shared.whenEncoded('messagepack').then(() => seen.push('messagepack'));
    await new Promise((resolve) => setImmediate(resolve));
    expect(seen).toEqual([]);
    await shared.prepare(jsonProtocol);
    await json;
    expect(seen).toEqual(['json', 'json again']);
    // Already there: at once. Encoded without prepare (chunks): told too.
    await shared.whenEncoded('json');
    shared.chunks(messagePackProtocol);
    await new Promise((resolve) => setImmediate(resolve));
    expect(seen).toEqual(['json', 'json again', 'messagepack']);
    // An encoding that fails still ends the wait (the caller's Completion reports the error).
    const bad = new PreEncoded({ n: 10n });
    const waited = bad.whenEncoded('json');
    await bad.prepare(jsonProtocol);
    await waited;
  });
});
