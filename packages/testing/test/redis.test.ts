import { createConnection } from 'node:net';
import { describe, expect, it } from 'vitest';
import { startRedis } from '../src/redis';

// Speaks RESP by hand so this package keeps depending on nothing.
function command(port: number, ...args: string[]): Promise<string> {
  return new Promise((resolve, reject) => {
    const socket = createConnection(port, '127.0.0.1');
    let reply = '';
    socket.on('data', (chunk) => {
      reply += chunk.toString();
      if (reply.endsWith('\r\n')) {
        socket.end();
        resolve(reply);
      }
    });
    socket.on('error', reject);
    socket.write(`*${args.length}\r\n${args.map((a) => `$${Buffer.byteLength(a)}\r\n${a}\r\n`).join('')}`);
  });
}

describe('startRedis', () => {
  it('starts a private server, and with appendonly its data survives a SIGKILL and restart', async () => {
    const redis = await startRedis({ appendonly: true });
    try {
      expect(redis.url).toBe(`redis://127.0.0.1:${redis.port}`);
      expect(await command(redis.port, 'SET', 'k', 'v1')).toBe('+OK\r\n');
      // appendfsync everysec: ask for the write to reach the file before the kill.
      expect(await command(redis.port, 'CONFIG', 'SET', 'appendfsync', 'always')).toBe('+OK\r\n');
      expect(await command(redis.port, 'SET', 'k', 'v2')).toBe('+OK\r\n');
      await redis.kill();
      expect(redis.running).toBe(false);
      await expect(command(redis.port, 'PING')).rejects.toThrow(/ECONNREFUSED/);
      await redis.start();
      expect(await command(redis.port, 'GET', 'k')).toBe('$2\r\nv2\r\n');
    } finally {
      await redis.stop();
    }
  }, 20_000);
});
