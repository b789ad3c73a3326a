// Baseline for bench/broadcast-fanout.ts: the least a WebSocket fan-out server can do. Every frame
// received is framed once (header + the same payload bytes) and that one buffer is written to every
// connected socket, with all frames of one event-loop turn coalesced into one write per socket.
// No hub protocol, no parsing of payloads, no per-receiver serialization, no compression.
// Run: node --import tsx bench/lib/raw-fanout-server.ts (prints the URL it listens on).
import { createHash } from 'node:crypto';
import { createServer } from 'node:http';
import type { Socket } from 'node:net';

const GUID = '258EAFA5-E914-47DA-95CA-C5AB0DC85B11';
const clients = new Set<Socket>();
let pending: Buffer[] = [];

/** An unmasked server frame: FIN + opcode, then the 7/16/64-bit length, then the payload. */
function frame(opcode: number, payload: Buffer): Buffer {
  const n = payload.length;
  const head = n < 126 ? Buffer.from([0x80 | opcode, n]) : n < 65_536 ? Buffer.alloc(4) : Buffer.alloc(10);
  if (n >= 126 && n < 65_536) {
    head[0] = 0x80 | opcode;
    head[1] = 126;
    head.writeUInt16BE(n, 2);
  } else if (n >= 65_536) {
    head[0] = 0x80 | opcode;
    head[1] = 127;
    head.writeBigUInt64BE(BigInt(n), 2);
  }
  return Buffer.concat([head, payload]);
}

function flush(): void {
  const batch = pending.length === 1 ? pending[0] : Buffer.concat(pending);
  pending = [];
  for (const socket of clients) if (socket.writable) socket.write(batch);
}

function fanOut(opcode: number, payload: Buffer): void {
  if (pending.length === 0) setImmediate(flush);
  pending.push(frame(opcode, payload));
}

/** Reads masked client frames (unfragmented, as the benchmark's clients send them). */
function reader(socket: Socket): (chunk: Buffer) => void {
  let buffered: Buffer = Buffer.alloc(0);
  return (chunk) => {
    buffered = buffered.length ? Buffer.concat([buffered, chunk]) : chunk;
    for (;;) {
      if (buffered.length < 2) return;
      const opcode = buffered[0] & 0x0f;
      let length = buffered[1] & 0x7f;
      let offset = 2;
      if (length === 126) {
        if (buffered.length < 4) return;
        length = buffered.readUInt16BE(2);
        offset = 4;
      } else if (length === 127) {
        if (buffered.length < 10) return;
        length = Number(buffered.readBigUInt64BE(2));
        offset = 10;
      }
      const masked = (buffered[1] & 0x80) !== 0;
      const total = offset + (masked ? 4 : 0) + length;
      if (buffered.length < total) return;
      const payload = Buffer.from(buffered.subarray(total - length, total));
      if (masked) {
        const key = buffered.subarray(offset, offset + 4);
        for (let i = 0; i < payload.length; i++) payload[i] ^= key[i & 3];
      }
      buffered = buffered.subarray(total);
      if (opcode === 0x1 || opcode === 0x2) fanOut(opcode, payload);
      else if (opcode === 0x9) socket.write(frame(0xa, payload));
      else if (opcode === 0x8) {
        clients.delete(socket);
        socket.end(frame(0x8, payload.subarray(0, 2)));
        return;
      }
    }
  };
}

const server = createServer((_req, res) => {
  res.statusCode = 426;
  res.end('WebSocket only\n');
});

server.on('upgrade', (req, socket: Socket) => {
  const key = req.headers['sec-websocket-key'];
  if (typeof key !== 'string') {
    socket.end('HTTP/1.1 400 Bad Request\r\n\r\n');
    return;
  }
  const accept = createHash('sha1').update(key + GUID).digest('base64');
  socket.write(`HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: ${accept}\r\n\r\n`);
  socket.setNoDelay(true);
  clients.add(socket);
  socket.on('data', reader(socket));
  socket.on('close', () => clients.delete(socket));
  socket.on('error', () => clients.delete(socket));
});

server.listen(0, '127.0.0.1', () => {
  const address = server.address();
  const port = typeof address === 'object' && address ? address.port : 0;
  console.log(`RAW fan-out listening on ws://127.0.0.1:${port}`);
});

const stop = (): void => {
  for (const socket of clients) socket.destroy();
  server.close(() => process.exit(0));
};
process.on('SIGTERM', stop);
process.on('SIGINT', stop);
