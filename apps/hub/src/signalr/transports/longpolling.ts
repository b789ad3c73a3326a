// Long polling transport: the receive half is a sequence of GETs. The first poll answers 200 with
// an empty body at once; later polls are held until messages are queued (then answered with all of
// them) or until longPollTimeoutMs passes (200, empty). Once the connection ended, a poll gets 204.
// A second poll while one is held gets 409.
import type { IncomingMessage, ServerResponse } from 'node:http';
import type { Clock, Timer } from '../clock';
import type { Transport, TransportSink } from './transport';

/** A poll answer stops collecting messages past this size; the rest goes in the next poll. */
const MAX_BATCH_BYTES = 1024 * 1024;

export class LongPollingTransport implements Transport {
  readonly name = 'LongPolling' as const;
  readonly formats = ['Text', 'Binary'] as const;
  readonly inherentKeepAlive = true;
  readonly batches = true;
  readonly framer = undefined;
  private poll: ServerResponse | undefined;
  private pollTimer: Timer | undefined;
  private batch: Buffer[] = [];
  private batchBytes = 0;
  private ended = false;
  /** When the last poll was answered (or dropped); the idle check measures from here. */
  private lastPollEnded: number;
  binary = false;

  /** The transport is created by the first poll, which the caller answers at once. */
  constructor(
    private readonly sink: TransportSink,
    private readonly pollTimeoutMs: number,
    private readonly clock: Clock,
  ) {
    this.lastPollEnded = clock.now();
  }

  idleSince(): number | undefined {
    return this.poll ? undefined : this.lastPollEnded;
  }

  /** Handles one GET. The caller answered the very first poll already. */
  handlePoll(req: IncomingMessage, res: ServerResponse): void {
    if (this.poll) {
      res.statusCode = 409;
      res.setHeader('Content-Type', 'text/plain');
      res.end('A poll is already outstanding for this connection.');
      return;
    }
    if (this.ended && this.batch.length === 0) {
      res.statusCode = 204;
      res.end();
      return;
    }
    this.poll = res;
    req.on('close', () => {
      if (this.poll === res && !res.writableEnded) this.dropPoll();
    });
    if (this.batch.length > 0) {
      this.answer();
      return;
    }
    this.sink.writable();
    if (this.poll === res) {
      this.pollTimer = this.clock.setTimeout(() => this.answer(), this.pollTimeoutMs);
    }
  }

  private dropPoll(): void {
    this.pollTimer?.cancel();
    this.pollTimer = undefined;
    this.poll = undefined;
    this.lastPollEnded = this.clock.now();
  }

  private answer(): void {
    const res = this.poll;
    if (!res) return;
    this.dropPoll();
    if (this.batch.length === 0 && this.ended) {
      res.statusCode = 204;
      res.end();
      return;
    }
    const body = this.batch.length === 1 ? this.batch[0] : Buffer.concat(this.batch, this.batchBytes);
    this.batch = [];
    this.batchBytes = 0;
    res.statusCode = 200;
    res.setHeader('Content-Type', this.binary ? 'application/octet-stream' : 'text/plain; charset=utf-8');
    res.setHeader('Cache-Control', 'no-cache');
    res.end(body);
  }

  canWrite(): boolean {
    return this.poll !== undefined && this.batchBytes < MAX_BATCH_BYTES && !this.ended;
  }

  write(bytes: Buffer, binary: boolean): void {
    this.binary = binary;
    this.batch.push(bytes);
    this.batchBytes += bytes.length;
  }

  flush(): void {
    if (this.poll && this.batch.length > 0) this.answer();
  }

  close(): void {
    if (this.ended) return;
    this.ended = true;
    if (this.poll) this.answer();
  }

  terminate(): void {
    this.ended = true;
    this.batch = [];
    this.batchBytes = 0;
    if (this.poll) this.answer();
  }
}
