// Baseline for bench/broadcast-fanout.ts: a bare `ws` server that forwards every frame it receives,
// bytes unchanged and framed once per receiver, to every connected client. No parsing, no protocol.
// Run: node --import tsx bench/lib/raw-fanout-server.ts (prints the URL it listens on).
import { WebSocketServer, type RawData } from 'ws';

const wss = new WebSocketServer({ host: '127.0.0.1', port: 0, perMessageDeflate: false });

wss.on('connection', (socket) => {
  socket.on('message', (data: RawData, isBinary: boolean) => {
    const frame = Buffer.isBuffer(data) ? data : Array.isArray(data) ? Buffer.concat(data) : Buffer.from(data);
    for (const client of wss.clients) {
      if (client.readyState === client.OPEN) client.send(frame, { binary: isBinary });
    }
  });
});

wss.on('listening', () => {
  const address = wss.address();
  const port = typeof address === 'object' && address ? address.port : 0;
  console.log(`RAW fan-out listening on ws://127.0.0.1:${port}`);
});

const stop = (): void => {
  for (const client of wss.clients) client.terminate();
  wss.close(() => process.exit(0));
};
process.on('SIGTERM', stop);
process.on('SIGINT', stop);
