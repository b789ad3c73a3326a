// The child-process contract the hub's `npm start` relies on: @cam/services/processes resolves through
// the package's exports, and the node arguments it gives name files that exist.
import { existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { CLI_MAIN, WORKER_MAIN, servicesProcessArgs, workerProcessArgs } from '@cam/services/processes';

describe('@cam/services/processes', () => {
  it('is reached through the package exports, and points at files that exist', () => {
    const resolved = createRequire(import.meta.url).resolve('@cam/services/processes');
    expect(resolved).toBe(fileURLToPath(new URL('../src/processes.ts', import.meta.url)));
    expect(existsSync(WORKER_MAIN)).toBe(true);
    expect(existsSync(CLI_MAIN)).toBe(true);
  });

  it('runs a worker with the hub, id and capacity it is given, and the services with the hub', () => {
    expect(workerProcessArgs({ hubUrl: 'http://127.0.0.1:1', id: 'w-1', capacity: 5 })).toEqual([
      '--import',
      'tsx',
      WORKER_MAIN,
      '--hub',
      'http://127.0.0.1:1',
      '--id',
      'w-1',
      '--capacity',
      '5',
    ]);
    expect(workerProcessArgs({ hubUrl: 'http://h' })).toEqual(['--import', 'tsx', WORKER_MAIN, '--hub', 'http://h']);
    expect(servicesProcessArgs({ hubUrl: 'http://h/hub' })).toEqual([CLI_MAIN, 'services', '--hub', 'http://h/hub']);
  });
});
