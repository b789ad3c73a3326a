import { spawn, type ChildProcess } from 'node:child_process';
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { NoFlyZone, SarOperation } from '@cam/protocol';
import { CamClient } from '@cam/client';
import { startHub, type RunningHub } from '../../src/server';
import { CLI_MAIN } from '@cam/services/processes';

// The `cam` bin as a separate process, the way the e2e tests and users start it.

const root = fileURLToPath(new URL('../../../../', import.meta.url));
const bin = CLI_MAIN;

function cam(args: string[]): { child: ChildProcess; stderr: () => string; exited: Promise<number | null> } {
  const child = spawn(process.execPath, [bin, ...args], { cwd: root, stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  child.stderr!.on('data', (d: Buffer) => (err += d.toString()));
  child.stdout!.resume();
  const exited = new Promise<number | null>((resolve) => child.once('exit', (code) => resolve(code)));
  return { child, stderr: () => err, exited };
}

function waitForOutput(stderr: () => string, pattern: RegExp, child: ChildProcess, timeoutMs: number): Promise<void> {
  return new Promise((resolve, reject) => {
    const onData = () => {
      if (!pattern.test(stderr())) return;
      clearTimeout(timer);
      child.stderr!.off('data', onData);
      resolve();
    };
    const timer = setTimeout(() => {
      child.stderr!.off('data', onData);
      reject(new Error(`no ${pattern} within ${timeoutMs} ms; stderr:\n${stderr()}`));
    }, timeoutMs);
    child.stderr!.on('data', onData);
    onData();
  });
}

let hub: RunningHub;
beforeAll(async () => {
  hub = await startHub({ port: 0, host: '127.0.0.1' });
});
afterAll(async () => {
  await hub?.close();
});

describe('cam command line', () => {
  it('cam services runs as its own process: a SAR announcement gets a zone and one spawned unit', async () => {
    const proc = cam(['services', '--hub', hub.url, '--units', '1']);
    try {
      await waitForOutput(proc.stderr, /cam services: ready on/, proc.child, 30_000);
      const observer = await CamClient.connect({ url: `${hub.url}/hub`, ownerId: 'cli-observer', ownerKind: 'external' });
      const got = new Promise<[NoFlyZone, SarOperation]>((resolve, reject) => {
        let zone: NoFlyZone | undefined;
        let op: SarOperation | undefined;
        const timer = setTimeout(() => reject(new Error('no zone and active operation within 15 s')), 15_000);
        const check = () => {
          if (zone && op) {
            clearTimeout(timer);
            resolve([zone, op]);
          }
        };
        observer.on('NoFlyZone', (z) => {
          if (z.id === 'cli-sar' && z.active) zone = z;
          check();
        });
        observer.on('SarOperation', (o) => {
          if (o.id === 'cli-sar' && o.status === 'active') op = o;
          check();
        });
      });
      await observer.subscribe({ topics: ['NoFlyZone', 'SarOperation'] });
      await observer.publishSarOperation({ id: 'cli-sar', name: 'CLI', status: 'announced', area: { kind: 'circle', center: { lat: 37.7786, lon: -122.3893 }, radius: 60 } });
      const [zone, op] = await got;
      expect(zone.issuedBy).toBe('cam-services');
      expect(op.units).toEqual(['cli-sar-unit-1']);
      await observer.close();
    } finally {
      proc.child.kill('SIGTERM');
    }
    expect(await proc.exited).toBe(0);
  }, 60_000);

  it('cam run with a bad scenario exits 1 and names the line and field', async () => {
    const dir = mkdtempSync(join(tmpdir(), 'cam-cli-'));
    const file = join(dir, 'bad.yaml');
    writeFileSync(file, 'name: bad\nseed: 1\nduration: -3\nworld:\n  origin: { lat: 37.7, lon: -122.3 }\n');
    const proc = cam(['run', file, '--quiet']);
    expect(await proc.exited).toBe(1);
    expect(proc.stderr()).toMatch(/bad\.yaml:3:11: duration: /);
  }, 60_000);
});
