// Long polling and Server-Sent Events over plain HTTP requests, byte for byte: the order of
// requests the official clients use, the order signalrcore uses, and clear refusals.
import { request } from 'node:http';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { RawClient, negotiateToken } from './raw-client';
import { jsonRecord, splitRecords, write } from './wire';
import { expectStillServes, startDiagHub, type TestHub } from './hub';

const WAIT_MS = 8_000;

let hub: TestHub;
let witness: RawClient;

beforeAll(async () => {
  hub = await startDiagHub({ longPollTimeoutMs: 3_000 });
  witness = await RawClient.connect(hub.url);
});

afterAll(async () => {
  await witness?.close();
  await hub?.close();
});

async function call(method: string, token: string, body?: string): Promise<{ status: number; text: string }> {
  const res = await fetch(`${hub.url}/diag?id=${encodeURIComponent(token)}`, {
    method,
    body,
    headers: body !== undefined ? { 'Content-Type': 'text/plain' } : undefined,
    signal: AbortSignal.timeout(WAIT_MS),
  });
  return { status: res.status, text: await res.text() };
}

/** Polls until `count` records arrived (each poll is bounded by the 3 s poll timeout). */
async function pollRecords(token: string, count: number): Promise<Array<Record<string, unknown>>> {
  const out: Array<Record<string, unknown>> = [];
  const deadline = Date.now() + WAIT_MS;
  while (out.length < count) {
    if (Date.now() > deadline) throw new Error(`got ${out.length} of ${count} records by polling: ${JSON.stringify(out)}`);
    const r = await call('GET', token);
    expect(r.status).toBe(200);
    const { records } = splitRecords(Buffer.from(r.text));
    for (const rec of records) {
      const m = JSON.parse(rec.toString('utf8')) as Record<string, unknown>;
      if (m.type !== 6) out.push(m);
    }
  }
  return out;
}

describe('long polling', () => {
  it('the official clients order: first poll 200 empty at once, POST handshake, poll the answer, invoke, DELETE', async () => {
    const { token } = await negotiateToken(hub.url);
    const started = Date.now();
    const first = await call('GET', token);
    expect(first.status).toBe(200);
    expect(first.text).toBe('');
    expect(Date.now() - started).toBeLessThan(2_000); // not held for the 3 s poll timeout
    expect((await call('POST', token, jsonRecord({ protocol: 'json', version: 1 }))).status).toBe(200);
    const [handshake] = await pollRecords(token, 1);
    expect(handshake).toEqual({});
    expect((await call('POST', token, write.json.invocation('lp1', 'Echo', ['polled']))).status).toBe(200);
    const [done] = await pollRecords(token, 1);
    expect(done).toEqual({ type: 3, invocationId: 'lp1', result: 'polled' });
    const del = await call('DELETE', token);
    expect(del.status).toBe(202);
    const after = await call('GET', token);
    expect([204, 404]).toContain(after.status);
    await expectStillServes(witness);
  });

  it('several records in one POST are all handled', async () => {
    const { token } = await negotiateToken(hub.url);
    await call('GET', token);
    await call('POST', token, jsonRecord({ protocol: 'json', version: 1 }));
    await pollRecords(token, 1);
    const body = write.json.invocation('a', 'Echo', [1]) + write.json.invocation('b', 'Echo', [2]);
    expect((await call('POST', token, body)).status).toBe(200);
    const got = await pollRecords(token, 2);
    expect(got.map((m) => [m.invocationId, m.result])).toEqual([
      ['a', 1],
      ['b', 2],
    ]);
    await call('DELETE', token);
  });

  it("signalrcore's order: the handshake POST before the first poll is accepted (ASP.NET Core accepts it)", async () => {
    const { token } = await negotiateToken(hub.url);
    const post = await call('POST', token, jsonRecord({ protocol: 'json', version: 1 }));
    expect(post, 'POST before any GET').toEqual({ status: 200, text: '' });
    const [handshake] = await pollRecords(token, 1);
    expect(handshake).toEqual({});
    await call('DELETE', token);
    await expectStillServes(witness);
  });

  it('a POST on a WebSocket connection is refused and names the transport', async () => {
    const { token } = await negotiateToken(hub.url);
    const ws = await RawClient.connect(hub.url, 'json', { id: token });
    const post = await call('POST', token, write.json.invocation('x', 'Echo', [1]));
    // ASP.NET Core answers 405 here; any 4xx that says why is clear
    expect(post.status).toBeGreaterThanOrEqual(400);
    expect(post.status).toBeLessThan(500);
    expect(post.text).toMatch(/WebSocket/);
    expect((await ws.invoke('Echo', ['ws still fine'])).result).toBe('ws still fine');
    await ws.close();
  });

  it('a body over the maximum message size is refused, and the connection is not harmed for others', async () => {
    const { token } = await negotiateToken(hub.url);
    await call('GET', token);
    await call('POST', token, jsonRecord({ protocol: 'json', version: 1 }));
    await pollRecords(token, 1);
    const big = write.json.invocation('big', 'Echo', ['x'.repeat(200 * 1024)]);
    const r = await call('POST', token, big).catch((e: Error) => ({ status: -1, text: e.message }));
    // either the POST is refused (413) or the hub closes this connection with an error naming the limit
    if (r.status === 200) {
      const [close] = await pollRecords(token, 1);
      expect(close.type).toBe(7);
      expect(String(close.error)).toMatch(/maximum|size|limit/i);
    } else {
      expect(r.status).toBe(413);
    }
    await expectStillServes(witness);
  });
});

describe('Server-Sent Events', () => {
  /** Opens the event stream and collects `data:` records. */
  function openEvents(token: string): Promise<{ status: number; contentType: string; records: () => string[]; close: () => void }> {
    return new Promise((resolve, reject) => {
      const url = new URL(`${hub.url}/diag?id=${encodeURIComponent(token)}`);
      const req = request(url, { headers: { Accept: 'text/event-stream' } }, (res) => {
        let buffered = '';
        res.setEncoding('utf8');
        res.on('data', (c: string) => (buffered += c));
        res.on('error', () => {});
        resolve({
          status: res.statusCode ?? 0,
          contentType: String(res.headers['content-type'] ?? ''),
          // complete events only (ended by a blank line); their data lines joined as the SSE spec says
          records: () =>
            buffered
              .split(/\r?\n\r?\n/)
              .slice(0, -1)
              .map((event) =>
                event
                  .split(/\r?\n/)
                  .filter((l) => l.startsWith('data:'))
                  .map((l) => l.slice(l.startsWith('data: ') ? 6 : 5))
                  .join('\n'),
              )
              .join('')
              .split('\x1e')
              .filter((r) => r.length > 0),
          close: () => req.destroy(),
        });
      });
      req.on('error', reject);
      req.setTimeout(WAIT_MS * 4, () => req.destroy());
      req.end();
    });
  }

  async function until(check: () => boolean, what: string): Promise<void> {
    const deadline = Date.now() + WAIT_MS;
    while (!check()) {
      if (Date.now() > deadline) throw new Error(`waited ${WAIT_MS} ms for ${what}`);
      await new Promise<void>((r) => setTimeout(r, 10));
    }
  }

  it('event stream: text/event-stream, handshake answer and a completion arrive as data lines', async () => {
    const { token } = await negotiateToken(hub.url);
    const events = await openEvents(token);
    expect(events.status).toBe(200);
    expect(events.contentType).toMatch(/^text\/event-stream/);
    expect((await call('POST', token, jsonRecord({ protocol: 'json', version: 1 }))).status).toBe(200);
    await until(() => events.records().length >= 1, 'the handshake answer');
    expect(events.records()[0]).toBe('{}');
    await call('POST', token, write.json.invocation('sse1', 'Echo', ['over sse']));
    await until(() => events.records().length >= 2, 'the completion');
    expect(JSON.parse(events.records()[1])).toEqual({ type: 3, invocationId: 'sse1', result: 'over sse' });
    events.close();
    await expectStillServes(witness);
  });

  it('MessagePack over Server-Sent Events is refused in the handshake (text only)', async () => {
    const { token } = await negotiateToken(hub.url);
    const events = await openEvents(token);
    await call('POST', token, jsonRecord({ protocol: 'messagepack', version: 1 }));
    await until(() => events.records().length >= 1, 'the handshake answer');
    const answer = JSON.parse(events.records()[0]) as { error?: string };
    expect(answer.error).toMatch(/messagepack/);
    expect(answer.error).toMatch(/Text|Binary|transfer format/i);
    events.close();
    await expectStillServes(witness);
  });

  it('a second event stream on the same id is refused with 409', async () => {
    const { token } = await negotiateToken(hub.url);
    const first = await openEvents(token);
    const second = await openEvents(token);
    expect(second.status).toBe(409);
    second.close();
    first.close();
    await expectStillServes(witness);
  });
});
