import { open, type FileHandle } from 'node:fs/promises';
import type { IWritable } from '@mcap/core';

// An MCAP IWritable over a file, appending at the position it keeps itself.

export class FileWritable implements IWritable {
  private offset = 0n;
  private constructor(private readonly handle: FileHandle) {}

  static async create(path: string): Promise<FileWritable> {
    return new FileWritable(await open(path, 'w'));
  }

  async write(buffer: Uint8Array): Promise<void> {
    let done = 0;
    while (done < buffer.byteLength) {
      const { bytesWritten } = await this.handle.write(buffer, done, buffer.byteLength - done);
      done += bytesWritten;
    }
    this.offset += BigInt(buffer.byteLength);
  }

  position(): bigint {
    return this.offset;
  }

  async close(): Promise<void> {
    await this.handle.sync();
    await this.handle.close();
  }
}
