import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { until, within } from '@cam/testing';

// The preload of the hub's supervised children (src/children/exit-with-parent.mjs), with real
// processes: a child ends when its parent is SIGKILLed, and a child whose work is done exits while
// its parent lives (its IPC channel does not hold it).

const PRELOAD = fileURLToPath(new URL('../../src/children/exit-with-parent.mjs', import.meta.url));

/** Running (a zombie that no one reaped has ended: orphans may go to an init that does not reap). */
function alive(pid: number): boolean {
  try {
    return !/^\d+ \(.*\) Z/.test(readFileSync(`/proc/${pid}/stat`, 'utf8'));
  } catch {
    return false;
  }
}

/** A parent process that starts a child with the preload (running `code`) and prints the child's pid. */
function parentOf(code: string) {
  const script = `
    const { spawn } = require('node:child_process');
    const c = spawn(process.execPath, ['--import', ${JSON.stringify(PRELOAD)}, '-e', ${JSON.stringify(code)}], { stdio: ['ignore', 'ignore', 'ignore', 'ipc'] });
    c.on('exit', (code) => console.log('child exited ' + code));
    // The child says when it runs (its preload ran before): killing the parent earlier would test a start-up race instead.
    c.on('message', () => console.log('child ' + c.pid));
    setInterval(() => {}, 1000);`;
  const parent = spawn(process.execPath, ['-e', script], { stdio: ['ignore', 'pipe', 'inherit'] });
  let out = '';
  parent.stdout.on('data', (d: Buffer) => (out += d.toString()));
  const pid = until(() => Number(/child (\d+)/.exec(out)?.[1]) || undefined, 10_000, 'the child pid');
  return { parent, pid, output: () => out };
}

describe('supervised children', () => {
  it('end when their parent is killed', async () => {
    const { parent, pid } = parentOf("process.send('up'); setInterval(() => {}, 1000)");
    const child = await pid;
    expect(alive(child)).toBe(true);
    parent.kill('SIGKILL');
    await until(() => !alive(child), 10_000, 'the child to end after its parent was killed');
  });

  it('exit by themselves when their work is done, while the parent lives', async () => {
    const { parent, pid, output } = parentOf("process.send('up'); setTimeout(() => {}, 100)");
    try {
      await pid;
      await within(until(() => /child exited 0/.test(output()), 10_000, 'the child to exit'), 12_000, 'the child to exit');
    } finally {
      parent.kill('SIGKILL');
    }
  });
});
