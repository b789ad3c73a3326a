import * as zstd from '@foxglove/wasm-zstd';
import { McapWriter } from '@mcap/core';
import type { TopicName } from '@cam/protocol';
import { FileWritable } from './file';
import { TOPIC_NAMES, topicSchemaText } from './schemas';

// Writes CAM topics into an MCAP file: one channel per topic (named after it) with the topic's JSON Schema
// (schema encoding `jsonschema`, message encoding `json`), zstd-compressed chunks, plus attachments and metadata.
//
// McapWriter corrupts the file if a call starts before the previous one finished, and the headless runner
// publishes from synchronous code, so add() only queues (the message encoded at once, so later changes to the
// object do not leak in) and a single pump performs the writer calls one after another.

export const PROFILE = 'cam';
const LIBRARY = 'cam-sim recorder';
const CHUNK_SIZE = 1 << 20;
const encoder = new TextEncoder();

type Op =
  | { kind: 'message'; topic: TopicName; logTime: bigint; publishTime: bigint; data: Uint8Array }
  | { kind: 'attachment'; name: string; mediaType: string; logTime: bigint; data: Uint8Array }
  | { kind: 'metadata'; name: string; metadata: Map<string, string> };

export interface RecorderStats {
  messages: number;
  perTopic: Partial<Record<TopicName, number>>;
}

export class McapRecorder {
  private readonly channels = new Map<TopicName, number>();
  private readonly sequences = new Map<TopicName, number>();
  private readonly queue: Op[] = [];
  private head = 0;
  private pumping: Promise<void> | null = null;
  private failure: Error | null = null;
  private closed = false;
  private lastLogTime = 0n;
  readonly stats: RecorderStats = { messages: 0, perTopic: {} };

  private constructor(private readonly writer: McapWriter, private readonly file: FileWritable) {}

  /** Creates (or truncates) the file and writes the MCAP header. */
  static async create(path: string): Promise<McapRecorder> {
    await zstd.isLoaded;
    const file = await FileWritable.create(path);
    const writer = new McapWriter({
      writable: file,
      chunkSize: CHUNK_SIZE,
      compressChunk: (data) => ({ compression: 'zstd', compressedData: zstd.compress(data, 3) }),
    });
    await writer.start({ profile: PROFILE, library: LIBRARY });
    return new McapRecorder(writer, file);
  }

  /**
   * Queues one message. Log times must not go backwards (MCAP readers expect it of a recording made in order):
   * an earlier time is raised to the last one. publishTime defaults to the log time.
   */
  add(topic: TopicName, value: unknown, logTimeNs: bigint, publishTimeNs = logTimeNs): void {
    if (this.closed) throw new Error('recorder: add after close');
    const logTime = logTimeNs < this.lastLogTime ? this.lastLogTime : logTimeNs;
    this.lastLogTime = logTime;
    this.stats.messages++;
    this.stats.perTopic[topic] = (this.stats.perTopic[topic] ?? 0) + 1;
    this.push({ kind: 'message', topic, logTime, publishTime: publishTimeNs, data: encoder.encode(JSON.stringify(value)) });
  }

  attach(name: string, mediaType: string, data: string | Uint8Array, logTimeNs = this.lastLogTime): void {
    this.push({ kind: 'attachment', name, mediaType, logTime: logTimeNs, data: typeof data === 'string' ? encoder.encode(data) : data });
  }

  metadata(name: string, values: Record<string, string>): void {
    this.push({ kind: 'metadata', name, metadata: new Map(Object.entries(values)) });
  }

  /** Messages queued and not yet handed to the writer. */
  get backlog(): number {
    return this.queue.length - this.head;
  }

  /** Writes everything queued, then the summary and footer; the file is complete when this resolves. */
  async close(): Promise<void> {
    if (this.closed) return;
    this.closed = true;
    while (this.pumping) await this.pumping;
    try {
      if (!this.failure) await this.writer.end();
    } finally {
      await this.file.close();
    }
    if (this.failure) throw this.failure;
  }

  private push(op: Op): void {
    this.queue.push(op);
    this.kick();
  }

  private kick(): void {
    if (this.pumping) return;
    this.pumping = this.pump().then(() => {
      this.pumping = null;
      // Ops queued after the loop's last check but before this callback.
      if (this.backlog > 0 && !this.failure) this.kick();
    });
  }

  private async pump(): Promise<void> {
    // Yield once so that a burst of synchronous add() calls is queued before writing starts.
    await Promise.resolve();
    while (this.head < this.queue.length && !this.failure) {
      const op = this.queue[this.head];
      this.queue[this.head++] = undefined as unknown as Op; // let the written bytes go
      try {
        await this.write(op);
      } catch (err) {
        this.failure = err as Error;
      }
      if (this.head > 4096 && this.head * 2 > this.queue.length) {
        this.queue.splice(0, this.head);
        this.head = 0;
      }
    }
  }

  private async write(op: Op): Promise<void> {
    switch (op.kind) {
      case 'message': {
        const channelId = await this.channel(op.topic);
        const sequence = this.sequences.get(op.topic) ?? 0;
        this.sequences.set(op.topic, sequence + 1);
        await this.writer.addMessage({ channelId, sequence, logTime: op.logTime, publishTime: op.publishTime, data: op.data });
        return;
      }
      case 'attachment':
        await this.writer.addAttachment({ name: op.name, mediaType: op.mediaType, logTime: op.logTime, createTime: op.logTime, data: op.data });
        return;
      case 'metadata':
        await this.writer.addMetadata({ name: op.name, metadata: op.metadata });
    }
  }

  private async channel(topic: TopicName): Promise<number> {
    const known = this.channels.get(topic);
    if (known !== undefined) return known;
    if (!TOPIC_NAMES.includes(topic)) throw new Error(`recorder: '${topic}' is not a CAM topic`);
    const schemaId = await this.writer.registerSchema({ name: topic, encoding: 'jsonschema', data: encoder.encode(topicSchemaText(topic)) });
    const id = await this.writer.registerChannel({ topic, schemaId, messageEncoding: 'json', metadata: new Map() });
    this.channels.set(topic, id);
    return id;
  }
}

/** Seconds (simulation time) to MCAP nanoseconds. */
export const secondsToNs = (t: number): bigint => BigInt(Math.round(t * 1e9));
/** Milliseconds (hub time) to MCAP nanoseconds. */
export const msToNs = (t: number): bigint => BigInt(Math.round(t * 1e6));
