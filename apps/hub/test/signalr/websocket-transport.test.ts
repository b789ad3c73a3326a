// The WebSocket transport's two write paths over a real socket (ephemeral loopback port): frames
// pre-encoded once through ws's Sender, and the ws.send fallback. Both must put the same messages on
// the wire, in order, with the right frame type.
import type { AddressInfo } from 'node:net';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import WebSocket, { WebSocketServer } from 'ws';
import { systemClock } from '../../src/signalr/clock';
import { MessageType } from '../../src/signalr/messages';
import { Outbound } from '../../src/signalr/outbound';
import { jsonProtocol } from '../../src/signalr/protocols/json';
import { messagePackProtocol } from '../../src/signalr/protocols/messagepack';
import { WebSocketTransport } from '../../src/signalr/transports/websocket';
import { within } from './helpers';

describe('WebSocketTransport write paths', () => {
  let wss: WebSocketServer;
  let url: string;
  beforeAll(async () => {
    wss = new WebSocketServer({ port: 0, host: '127.0.0.1', perMessageDeflate: false });
    await new Promise<void>((resolve) => wss.once('listening', () => resolve()));
    url = `ws://127.0.0.1:${(wss.address() as AddressInfo).port}`;
  });
  afterAll(async () => {
    await new Promise<void>((resolve) => wss.close(() => resolve()));
  });

  /** A client socket and the server's WebSocket for it. */
  async function pair(): Promise<{ client: WebSocket; server: WebSocket }> {
    const server = within(new Promise<WebSocket>((resolve) => wss.once('connection', resolve)), 5000, 'the server socket');
    const client = new WebSocket(url, { perMessageDeflate: false });
    await within(new Promise((resolve, reject) => client.once('open', resolve).once('error', reject)), 5000, 'the client socket');
    return { client, server: await server };
  }

  function receive(client: WebSocket, count: number): Promise<Array<{ data: Buffer; binary: boolean }>> {
    const got: Array<{ data: Buffer; binary: boolean }> = [];
    return within(
      new Promise((resolve) => {
        client.on('message', (data: Buffer, binary) => {
          got.push({ data, binary });
          if (got.length === count) resolve(got);
        });
      }),
      5000,
      `${count} messages`,
    );
  }

  it('puts the same frames on the wire pre-encoded and through ws.send, sharing one framed buffer per message', async () => {
    const { client, server } = await pair();
    try {
      const framed = new WebSocketTransport(server, systemClock);
      const plain = new WebSocketTransport(server, systemClock, { preEncoded: false });
      expect(framed.framer).toBeDefined();
      expect(plain.framer).toBeUndefined();
      const messages = [
        new Outbound({ type: MessageType.Invocation, target: 'Hello', arguments: ['a'.repeat(200)] }),
        new Outbound({ type: MessageType.Invocation, target: 'Big', arguments: ['b'.repeat(70_000)] }),
      ];
      const got = receive(client, 8);
      for (const out of messages) {
        for (const [t, protocol] of [[framed, jsonProtocol], [plain, jsonProtocol], [framed, messagePackProtocol], [plain, messagePackProtocol]] as const) {
          t.write(out.bytes(protocol, t.framer), protocol.transferFormat === 'Binary');
        }
      }
      const frames = await got;
      expect(frames.map((f) => f.binary)).toEqual([false, false, true, true, false, false, true, true]);
      for (let i = 0; i < frames.length; i += 2) expect(frames[i].data.equals(frames[i + 1].data)).toBe(true);
      expect(frames[0].data.equals(jsonProtocol.write(messages[0].message))).toBe(true);
      expect(frames[6].data.equals(messagePackProtocol.write(messages[1].message))).toBe(true);
      // Framed once per protocol: the second receiver of a broadcast gets the very same buffer.
      expect(messages[0].bytes(jsonProtocol, framed.framer)).toBe(messages[0].bytes(jsonProtocol, framed.framer));
    } finally {
      client.terminate();
    }
  });
});
