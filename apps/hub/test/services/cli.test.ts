import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it, vi } from 'vitest';
import type { NoFlyZone, SarOperation } from '@cam/protocol';
import { CamClient } from '@cam/client';
import type { RunningHub } from '../../src/server';
import { COMMANDS, main } from '@cam/services/cli';
import { cam, waitForOutput } from './cam-process';
import { startCamHub } from '../cam/helpers';

// The `cam` bin as a separate process, the way the e2e tests and users start it.


let hub: RunningHub;
beforeAll(async () => {
  hub = await startCamHub();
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

/** Runs `cam` in this process, capturing what it writes. */
async function camHere(argv: string[]): Promise<{ code: number; out: string; err: string }> {
  let out = '';
  let err = '';
  const o = vi.spyOn(process.stdout, 'write').mockImplementation((c) => ((out += String(c)), true));
  const e = vi.spyOn(process.stderr, 'write').mockImplementation((c) => ((err += String(c)), true));
  try {
    return { code: await main(argv), out, err };
  } finally {
    o.mockRestore();
    e.mockRestore();
  }
}

const DEMO = 'scenarios/oracle-park-sar.json';

describe('cam arguments', () => {
  it('the issue example: an unknown flag on cam run fails as its own process, naming the flag', async () => {
    const proc = cam(['run', DEMO, '--bogus', 'x']);
    expect(await proc.exited).toBe(1);
    expect(proc.stderr()).toContain('cam run: unknown option --bogus');
  }, 60_000);

  it.each([
    ['an unknown flag', ['run', DEMO, '--bogus', 'x'], 'unknown option --bogus'],
    ['an unknown short flag', ['run', DEMO, '-z'], 'unknown option -z'],
    ['an unknown flag after good ones', ['services', '--hub', 'http://127.0.0.1:1', '--unit', '2'], 'unknown option --unit'],
    ['a value missing at the end', ['run', DEMO, '--out'], '--out needs a value (FILE)'],
    ['a value given to a flag', ['run', DEMO, '--quiet=yes'], '--quiet is a flag and takes no value'],
    ['not a number', ['sar', '--hub', 'http://127.0.0.1:1', '--lat', 'north', '--lon', '0', '--radius', '5'], "--lat: 'north' is not a number"],
    ['an empty number', ['sar', '--hub', 'http://127.0.0.1:1', '--lat=', '--lon', '0', '--radius', '5'], "--lat: '' is not a number"],
    ['a number out of range', ['sar', '--hub', 'http://127.0.0.1:1', '--lat', '91', '--lon', '0', '--radius', '5'], '--lat: 91 is out of range [-90, 90]'],
    ['a fraction where a count is needed', ['services', '--hub', 'http://127.0.0.1:1', '--units', '2.5'], '--units: 2.5 is not a whole number'],
    ['a required option missing', ['sar', '--lat', '1', '--lon', '0', '--radius', '5'], 'missing --hub URL'],
    ['a required number missing', ['sar', '--hub', 'http://127.0.0.1:1', '--lon', '0', '--radius', '5'], 'missing --lat (a number from -90 to 90)'],
    ['a URL that is not one', ['services', '--hub', 'localhost 8080'], "--hub: 'localhost 8080' is not a URL"],
    ['a URL of the wrong scheme', ['run', DEMO, '--hub', 'ws://127.0.0.1:1'], "--hub: 'ws://127.0.0.1:1' must be an http:// or https:// URL"],
    ['a choice outside the list', ['worker', '--hub', 'http://127.0.0.1:1', '--protocol', 'xml'], "--protocol: must be one of json, messagepack, got 'xml'"],
    ['a missing positional', ['run'], 'missing <scenario.json|yaml>'],
    ['an extra positional', ['run', DEMO, 'again.json'], "unexpected argument 'again.json'"],
    ['a live-only flag on a headless run', ['run', DEMO, '--keep'], '--keep needs --hub'],
  ])('%s is an error that names it, exit 1', async (_what, argv, message) => {
    const r = await camHere(argv);
    expect(r.code).toBe(1);
    expect(r.err).toContain(`cam ${argv[0]}: ${message}`);
    expect(r.err).toContain(`see: cam ${argv[0]} --help`);
    expect(r.out).toBe('');
  });

  it('an unknown command exits 2 and lists the commands', async () => {
    const r = await camHere(['rnu', DEMO]);
    expect(r.code).toBe(2);
    expect(r.err).toContain("cam: unknown command 'rnu'");
    for (const c of COMMANDS) expect(r.err).toContain(`  ${c.name} `);
  });

  it('every command has --help (and -h, and cam help NAME) that lists each of its options, exit 0', async () => {
    expect(COMMANDS.map((c) => c.name)).toEqual(expect.arrayContaining(['run', 'services', 'sar', 'worker']));
    for (const c of COMMANDS) {
      const long = await camHere([c.name, '--help']);
      expect(long.code).toBe(0);
      expect(long.out).toMatch(new RegExp(`^usage: cam ${c.name}`));
      expect(long.out).toContain('--help');
      expect((await camHere([c.name, '-h'])).out).toBe(long.out);
      expect((await camHere(['help', c.name])).out).toBe(long.out);
      // --help wins over anything else on the line, even a bad flag.
      expect((await camHere([c.name, '--bogus', '--help'])).code).toBe(0);
    }
    const run = await camHere(['run', '--help']);
    for (const flag of ['--out FILE', '--quiet', '--hub URL', '--external-services', '--keep']) expect(run.out).toContain(flag);
  });

  it('a value that starts with a dash is taken after =, and `--` ends the options', async () => {
    const r = await camHere(['sar', '--hub', 'http://127.0.0.1:1', '--lat=-91', '--lon', '0', '--radius', '5']);
    expect(r.err).toContain('--lat: -91 is out of range [-90, 90]');
    const s = await camHere(['run', '--', '--bogus']);
    expect(s.code).toBe(1);
    expect(s.err).not.toContain('unknown option');
    expect(s.err).toMatch(/--bogus/); // the scenario file named --bogus does not exist
  });
});
