import { open, type FileHandle } from 'node:fs/promises';
import * as zstd from '@foxglove/wasm-zstd';
import { McapIndexedReader, type IReadable } from '@mcap/core';
import { TOPICS, type TopicName, type TopicPayload } from '@cam/protocol';

// Reads a CAM recording back with @mcap/core's indexed reader (chunk CRCs checked), decoding each message by its
// channel's topic.

class FileReadable implements IReadable {
  constructor(private readonly handle: FileHandle) {}
  async size(): Promise<bigint> {
    return BigInt((await this.handle.stat()).size);
  }
  async read(offset: bigint, size: bigint): Promise<Uint8Array> {
    const buffer = new Uint8Array(Number(size));
    let done = 0;
    while (done < buffer.byteLength) {
      const { bytesRead } = await this.handle.read(buffer, done, buffer.byteLength - done, Number(offset) + done);
      if (bytesRead === 0) throw new Error(`recording: unexpected end of file at byte ${Number(offset) + done}`);
      done += bytesRead;
    }
    return buffer;
  }
}

export type RecordedMessage = { [K in TopicName]: { topic: K; value: TopicPayload<K>; logTime: bigint; sequence: number } }[TopicName];

export interface Recording {
  reader: McapIndexedReader;
  /** Messages in log-time order, decoded (not validated: use the channel's schema for that). */
  messages(options?: { startTime?: bigint; topics?: TopicName[] }): AsyncGenerator<RecordedMessage>;
  /** An attachment's text, or undefined. */
  attachment(name: string): Promise<string | undefined>;
  /** A metadata record's map, or undefined. */
  metadata(name: string): Promise<Record<string, string> | undefined>;
  close(): Promise<void>;
}

const decoder = new TextDecoder();

export async function openRecording(path: string): Promise<Recording> {
  await zstd.isLoaded;
  const handle = await open(path, 'r');
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileReadable(handle),
      decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
    });
    const topicOf = (channelId: number): TopicName => {
      const topic = reader.channelsById.get(channelId)?.topic;
      if (!topic || !(topic in TOPICS)) throw new Error(`recording: channel ${channelId} ('${topic}') is not a CAM topic`);
      return topic as TopicName;
    };
    return {
      reader,
      async *messages(options = {}) {
        for await (const m of reader.readMessages({ startTime: options.startTime, topics: options.topics, validateCrcs: true })) {
          yield { topic: topicOf(m.channelId), value: JSON.parse(decoder.decode(m.data)), logTime: m.logTime, sequence: m.sequence } as RecordedMessage;
        }
      },
      async attachment(name) {
        for await (const a of reader.readAttachments({ name, validateCrcs: true })) return decoder.decode(a.data);
        return undefined;
      },
      async metadata(name) {
        for await (const m of reader.readMetadata({ name })) return Object.fromEntries(m.metadata);
        return undefined;
      },
      close: () => handle.close(),
    };
  } catch (err) {
    await handle.close();
    throw err;
  }
}
