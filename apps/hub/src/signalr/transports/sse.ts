// Server-Sent Events transport: the receive half of a text-only connection (the client POSTs its
// messages). Each message becomes one event; a payload containing newlines is split over several
// `data:` lines, which the client's EventSource joins back with '\n'.
import type { ServerResponse } from 'node:http';
import type { Framer } from '../outbound';
import type { Transport, TransportSink } from './transport';

export const sseFramer: Framer = {
  key: ':sse',
  frame(bytes: Buffer): Buffer {
    // Text only: the binary flag never applies.
    if (bytes.indexOf(0x0a) < 0 && bytes.indexOf(0x0d) < 0) {
      return Buffer.concat([DATA, bytes, END]);
    }
    const lines = bytes.toString('utf8').split(/\r\n|\r|\n/);
    return Buffer.from(lines.map((l) => 'data: ' + l).join('\n') + '\n\n', 'utf8');
  },
};
const DATA = Buffer.from('data: ');
const END = Buffer.from('\n\n');

export class ServerSentEventsTransport implements Transport {
  readonly name = 'ServerSentEvents' as const;
  readonly formats = ['Text'] as const;
  readonly inherentKeepAlive = false;
  readonly batches = false;
  readonly framer = sseFramer;
  private blocked = false;
  private ended = false;

  constructor(
    private readonly res: ServerResponse,
    private readonly sink: TransportSink,
  ) {
    res.statusCode = 200;
    res.setHeader('Content-Type', 'text/event-stream');
    res.setHeader('Cache-Control', 'no-cache');
    res.setHeader('X-Accel-Buffering', 'no');
    res.flushHeaders();
    res.on('drain', () => {
      if (this.blocked) {
        this.blocked = false;
        sink.writable();
      }
    });
    res.on('close', () => {
      this.ended = true;
      sink.transportClosed(this, true);
    });
  }

  canWrite(): boolean {
    if (this.ended) return false;
    if (this.res.writableNeedDrain) {
      this.blocked = true;
      return false;
    }
    return true;
  }

  write(bytes: Buffer): void {
    if (!this.ended) this.res.write(bytes);
  }

  flush(): void {}

  close(): void {
    if (!this.ended) {
      this.ended = true;
      this.res.end();
    }
  }

  terminate(): void {
    this.ended = true;
    this.res.destroy();
  }
}
