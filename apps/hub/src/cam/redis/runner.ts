import { createHash } from 'node:crypto';
import type { ScriptSource } from './scripts';

// Runs the store's Lua scripts by SHA (EVALSHA), sending the source once when Redis does not know
// it (a fresh or restarted server answers NOSCRIPT). Commands issued in one turn of the event loop go
// out together: node-redis pipelines them on its one socket.

/** The part of a node-redis client the store uses. */
export interface RedisCommands {
  sendCommand(args: readonly string[]): Promise<unknown>;
}

export type Reply = string | number | null | Reply[];

export class ScriptRunner {
  private readonly shas = new Map<string, string>();

  constructor(private readonly redis: RedisCommands) {}

  async run(script: ScriptSource, args: readonly (string | number)[]): Promise<Reply> {
    let sha = this.shas.get(script.name);
    if (!sha) this.shas.set(script.name, (sha = createHash('sha1').update(script.lua).digest('hex')));
    const argv = args.map(String);
    try {
      return (await this.redis.sendCommand(['EVALSHA', sha, '0', ...argv])) as Reply;
    } catch (error) {
      if (!(error instanceof Error) || !error.message.startsWith('NOSCRIPT')) throw error;
      // EVAL also caches the script, so the next call by SHA finds it.
      return (await this.redis.sendCommand(['EVAL', script.lua, '0', ...argv])) as Reply;
    }
  }
}
