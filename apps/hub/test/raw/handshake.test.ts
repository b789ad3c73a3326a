// The handshake over a bare WebSocket: what official clients of other languages send (binary
// frames, version 0, no negotiate), and clear refusals for broken requests and for silence.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { RawClient } from './raw-client';
import { jsonRecord, write } from './wire';
import { expectStillServes, startDiagHub, type TestHub } from './hub';

const HANDSHAKE_TIMEOUT_MS = 300;

let hub: TestHub;
let witness: RawClient;

beforeAll(async () => {
  hub = await startDiagHub({ handshakeTimeoutMs: HANDSHAKE_TIMEOUT_MS });
  witness = await RawClient.connect(hub.url);
});

afterAll(async () => {
  await witness?.close();
  await hub?.close();
});

/** Sends `request` as the first frame and returns the handshake answer and how the socket ended. */
async function refusedHandshake(request: string | Buffer, binary = false): Promise<string> {
  const c = await RawClient.open(hub.url);
  c.send(request, binary);
  const answer = await c.handshake();
  expect(typeof answer.error, `handshake answer ${JSON.stringify(answer)}`).toBe('string');
  await c.socketClosed();
  return String(answer.error);
}

describe('accepted handshakes', () => {
  it('json, version 1, in a text frame: answered with an empty object and no further fields', async () => {
    const c = await RawClient.open(hub.url);
    c.send(jsonRecord({ protocol: 'json', version: 1 }));
    expect(await c.handshake()).toEqual({});
    expect((await c.invoke('Echo', [1])).result).toBe(1);
    await c.close();
  });

  it('json in a binary frame (the Java client does this)', async () => {
    const c = await RawClient.connect(hub.url, 'json', { binaryHandshake: true });
    c.send(Buffer.from(write.json.invocation('b1', 'Echo', ['binary'])), true);
    const done = await c.next((m) => m.type === 3 && m.invocationId === 'b1');
    expect(done.result).toBe('binary');
    await c.close();
  });

  it('json version 0 (signalrcore sends it)', async () => {
    const c = await RawClient.connect(hub.url, 'json', { version: 0 });
    expect((await c.invoke('Echo', ['v0'])).result).toBe('v0');
    await c.close();
  });

  it('messagepack version 1', async () => {
    const c = await RawClient.connect(hub.url, 'messagepack');
    const done = await c.invoke('Echo', [{ a: [1, 2, 3], b: 'x' }]);
    expect(done.result).toEqual({ a: [1, 2, 3], b: 'x' });
    await c.close();
  });

  it('without negotiate (skipNegotiation): a WebSocket with no id gets a connection', async () => {
    const c = await RawClient.connect(hub.url, 'json', { id: null });
    const done = await c.invoke('ConnectionId', []);
    expect(typeof done.result).toBe('string');
    expect(String(done.result).length).toBeGreaterThan(0);
    await c.close();
  });

  it('a handshake split over two frames is accepted', async () => {
    const c = await RawClient.open(hub.url);
    const request = jsonRecord({ protocol: 'json', version: 1 });
    c.send(request.slice(0, 7));
    c.send(request.slice(7));
    expect(await c.handshake()).toEqual({});
    await c.close();
  });

  it('a handshake and an invocation in one frame: both are handled', async () => {
    const c = await RawClient.open(hub.url);
    c.send(jsonRecord({ protocol: 'json', version: 1 }) + write.json.invocation('x1', 'Echo', ['same frame']));
    expect(await c.handshake()).toEqual({});
    const done = await c.next((m) => m.type === 3 && m.invocationId === 'x1');
    expect(done.result).toBe('same frame');
    await c.close();
  });
});

describe('broken handshakes', () => {
  it('not JSON', async () => {
    const error = await refusedHandshake('this is not json\x1e');
    expect(error).toMatch(/handshake/i);
    expect(error).toMatch(/json/i);
    await expectStillServes(witness);
  });

  it('JSON but not an object', async () => {
    const error = await refusedHandshake('[1,2]\x1e');
    expect(error).toMatch(/handshake/i);
    await expectStillServes(witness);
  });

  it('unknown protocol', async () => {
    const error = await refusedHandshake(jsonRecord({ protocol: 'xml', version: 1 }));
    expect(error).toMatch(/'?xml'?/);
    expect(error).toMatch(/not supported|unknown|unsupported/i);
    await expectStillServes(witness);
  });

  it('missing protocol', async () => {
    const error = await refusedHandshake(jsonRecord({ version: 1 }));
    expect(error).toMatch(/protocol/);
    await expectStillServes(witness);
  });

  it('missing version', async () => {
    const error = await refusedHandshake(jsonRecord({ protocol: 'json' }));
    expect(error).toMatch(/version/);
    await expectStillServes(witness);
  });

  it('version of the wrong type', async () => {
    const error = await refusedHandshake(jsonRecord({ protocol: 'json', version: 'one' }));
    expect(error).toMatch(/version/);
    await expectStillServes(witness);
  });

  it('unsupported version', async () => {
    const error = await refusedHandshake(jsonRecord({ protocol: 'json', version: 99 }));
    expect(error).toMatch(/99/);
    expect(error).toMatch(/version/i);
    await expectStillServes(witness);
  });

  it('unsupported messagepack version', async () => {
    const error = await refusedHandshake(jsonRecord({ protocol: 'messagepack', version: 42 }), true);
    expect(error).toMatch(/42/);
    await expectStillServes(witness);
  });

  it('an invocation instead of a handshake', async () => {
    const error = await refusedHandshake(write.json.invocation('1', 'Echo', ['x']));
    expect(error).toMatch(/protocol/);
    await expectStillServes(witness);
  });
});

describe('handshake timeout', () => {
  it('a client that never sends a handshake is closed after the handshake timeout', async () => {
    const c = await RawClient.open(hub.url);
    const started = Date.now();
    const closed = await c.socketClosed(HANDSHAKE_TIMEOUT_MS + 5_000);
    const elapsed = Date.now() - started;
    expect(elapsed).toBeGreaterThanOrEqual(HANDSHAKE_TIMEOUT_MS - 50);
    expect(closed.code).not.toBe(1006); // a close frame, not a dropped socket
    await expectStillServes(witness);
  });

  it('a client that sends half a handshake is closed after the handshake timeout too', async () => {
    const c = await RawClient.open(hub.url);
    c.send('{"protocol":"js');
    const started = Date.now();
    await c.socketClosed(HANDSHAKE_TIMEOUT_MS + 5_000);
    expect(Date.now() - started).toBeGreaterThanOrEqual(HANDSHAKE_TIMEOUT_MS - 50);
    await expectStillServes(witness);
  });

  it('the witness, handshaken long ago, is not subject to the handshake timeout', async () => {
    await new Promise<void>((resolve) => setTimeout(resolve, HANDSHAKE_TIMEOUT_MS * 2));
    expect(witness.isOpen).toBe(true);
    await expectStillServes(witness);
  });
});
