import { spawn } from 'node:child_process';
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it, vi } from 'vitest';
import { main } from '../src/cli';

// `cam detect` as a separate process, the way scripts call it.

const root = fileURLToPath(new URL('../../../', import.meta.url));
const bin = fileURLToPath(new URL('../bin/cam.mjs', import.meta.url));
const dir = mkdtempSync(join(tmpdir(), 'cam-detect-'));

function cam(args: string[], stdin?: string): Promise<{ code: number | null; stdout: string; stderr: string }> {
  return new Promise((resolve, reject) => {
    const child = spawn(process.execPath, [bin, ...args], { cwd: root, stdio: ['pipe', 'pipe', 'pipe'] });
    let stdout = '';
    let stderr = '';
    child.stdout.on('data', (d: Buffer) => (stdout += d.toString()));
    child.stderr.on('data', (d: Buffer) => (stderr += d.toString()));
    const timer = setTimeout(() => {
      child.kill();
      reject(new Error(`cam ${args.join(' ')} did not exit within 30 s`));
    }, 30_000);
    child.once('exit', (code) => {
      clearTimeout(timer);
      resolve({ code, stdout, stderr });
    });
    child.stdin.end(stdin ?? '');
  });
}

/** The same entry point in this process (the error paths), with stdout and stderr captured. */
async function camHere(args: string[]): Promise<{ code: number; stdout: string; stderr: string }> {
  let stdout = '';
  let stderr = '';
  const out = vi.spyOn(process.stdout, 'write').mockImplementation((c: string | Uint8Array) => ((stdout += String(c)), true));
  const err = vi.spyOn(process.stderr, 'write').mockImplementation((c: string | Uint8Array) => ((stderr += String(c)), true));
  try {
    const code = await main(args);
    return { code, stdout, stderr };
  } finally {
    out.mockRestore();
    err.mockRestore();
  }
}

function file(name: string, doc: unknown): string {
  const path = join(dir, name);
  writeFileSync(path, typeof doc === 'string' ? doc : JSON.stringify(doc));
  return path;
}

const traffic = {
  states: [
    { id: 'west', position: [0, 0, 100], velocity: [10, 0, 0] },
    { id: 'east', position: [1000, 0, 100], velocity: [-10, 0, 0] },
    { id: 'twin', position: [1000, 30, 105], velocity: [-10, 0, 0] },
    { id: 'far', position: [5000, 5000, 100], velocity: [0, 0, 0] },
  ],
};
const params = ['--rpz', '50', '--hpz', '15', '--lookahead', '60'];

describe('cam detect', () => {
  it('prints conflicts and losses as JSON, each pair once with a < b', async () => {
    const r = await cam(['detect', file('traffic.json', traffic), ...params]);
    expect(r.stderr).toBe('');
    expect(r.code).toBe(0);
    const out = JSON.parse(r.stdout) as { conflicts: { a: string; b: string; tcpa: number; dcpa: number; tin: number | null; tout: number | null }[]; losses: { a: string; b: string; distance: number }[] };
    expect(out.conflicts.map((c) => `${c.a}-${c.b}`)).toEqual(['east-twin', 'east-west', 'twin-west']);
    const headOn = out.conflicts[1];
    expect(headOn.tcpa).toBeCloseTo(50, 9);
    expect(headOn.dcpa).toBeCloseTo(0, 9);
    expect(headOn.tin).toBeCloseTo(47.5, 9);
    expect(headOn.tout).toBeCloseTo(52.5, 9);
    // east and twin fly side by side 30 m apart: a loss now, a conflict without end (null)
    expect(out.conflicts[0]).toMatchObject({ tcpa: 0, dcpa: 30, tin: null, tout: null });
    expect(out.losses).toEqual([{ a: 'east', b: 'twin', distance: 30 }]);
    // twin passes west 30 m to the side
    expect(out.conflicts[2].dcpa).toBeCloseTo(30, 9);
  });

  it('reads standard input with -', async () => {
    const r = await cam(['detect', '-', ...params], JSON.stringify(traffic));
    expect(r.code).toBe(0);
    expect((JSON.parse(r.stdout) as { losses: unknown[] }).losses).toHaveLength(1);
  });

  it('--help prints the usage and exits 0', async () => {
    const r = await cam(['detect', '--help']);
    expect(r.code).toBe(0);
    expect(r.stdout).toMatch(/usage: cam detect/);
    expect(r.stdout).toMatch(/--lookahead s/);
  });

  it('fails with an error naming the flag or the field', async () => {
    const path = file('ok.json', traffic);
    const cases: [string[], RegExp][] = [
      [[path, ...params, '--radius', '3'], /--radius/],
      [[path, '--hpz', '15', '--lookahead', '60'], /missing --rpz/],
      [[path, '--rpz=-5', '--hpz', '15', '--lookahead', '60'], /--rpz: -5 is out of range/],
      [[path, '--rpz', '-5', '--hpz', '15', '--lookahead', '60'], /--rpz needs a value/],
      [[path, '--rpz', '50', '--hpz', 'x', '--lookahead', '60'], /--hpz: 'x'/],
      [[file('bad-vel.json', { states: [{ id: 'a', position: [0, 0, 0], velocity: [0, 0, 'up'] }] }), ...params], /states\.0\.velocity\.2: expected a finite number/],
      [[file('bad-pos.json', { states: [traffic.states[0], { id: 'b', position: [0, 0], velocity: [0, 0, 0] }] }), ...params], /states\.1\.position: expected an array of 3 numbers/],
      [[file('no-id.json', { states: [{ position: [0, 0, 0], velocity: [0, 0, 0] }] }), ...params], /states\.0\.id/],
      [[file('dup.json', { states: [traffic.states[0], traffic.states[0]] }), ...params], /states\.1\.id: duplicate id 'west'/],
      [[file('no-states.json', { agents: [] }), ...params], /states: expected an object/],
      [[file('broken.json', '{"states": ['), ...params], /broken\.json: .*JSON/],
      [[join(dir, 'missing.json'), ...params], /missing\.json/],
      [[...params], /missing <STATES\.json\|->/],
    ];
    for (const [args, pattern] of cases) {
      const r = await camHere(['detect', ...args]);
      expect(r.code, args.join(' ')).toBe(1);
      expect(r.stderr, args.join(' ')).toMatch(pattern);
      expect(r.stdout).toBe('');
    }
    // and through the real process: exit code 1, the message on stderr
    const proc = await cam(['detect', path, ...params, '--radius', '3']);
    expect(proc.code).toBe(1);
    expect(proc.stderr).toMatch(/cam detect: unknown option --radius/);
  });
});

describe('cam conflicts (flags only; the live test runs it against a hub)', () => {
  it('--help prints the usage; bad flags are errors naming them', async () => {
    const help = await cam(['conflicts', '--help']);
    expect(help.code).toBe(0);
    expect(help.stdout).toMatch(/usage: cam conflicts \[options\]/);
    expect(help.stdout).toMatch(/--hub URL/);
    const cases: [string[], RegExp][] = [
      [['--rpz', '30'], /missing --hub/],
      [['--hub', 'http://127.0.0.1:1', '--resolve', 'sideways'], /--resolve: /],
      [['--hub', 'http://127.0.0.1:1', '--rpz=-3'], /--rpz: /],
      [['--hub', 'http://127.0.0.1:1', '--types', 'quadrotor,blimp'], /--types: entry 1 'blimp'/],
      [['--hub', 'http://127.0.0.1:1', '--colour', 'red'], /--colour/],
    ];
    for (const [args, pattern] of cases) {
      const r = await camHere(['conflicts', ...args]);
      expect(r.code, args.join(' ')).toBe(1);
      expect(r.stderr, args.join(' ')).toMatch(pattern);
    }
  });
});
