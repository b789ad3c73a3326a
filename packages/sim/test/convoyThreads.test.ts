import { spawnSync } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { afterAll, describe, expect, it } from 'vitest';
import { DEFAULT_CONVOY_PARAMS } from '../src/convoy';
import { ConvoySwarm, type ConvoySwarmOptions } from '../src/convoySwarm';
import { ThreadedConvoySwarm } from '../src/convoyThreads';
import { Rng } from '../src/rng';

// Lanes (listLanes.ts) and their worker threads (convoyThreads.ts): a lane count gives the same
// numbers bit for bit in one thread or spread over threads, and agrees with the all-pairs step to
// rounding; a process that never closes its threaded swarm still exits.

const base = (n: number): ConvoySwarmOptions => ({ n, params: { ...DEFAULT_CONVOY_PARAMS }, route: [[0, 0, 150], [20_000, 0, 150]], speed: 40, maxAccel: 3, maxSpeed: 60 });

/** Two groups flying through each other (pairs enter and leave sigma: the list is rebuilt), as in convoySwarm.test.ts. */
function crossing<S extends ConvoySwarm>(s: S): S {
  const rng = new Rng(91);
  for (let i = 0; i < s.n; i++) {
    const east = i % 2 === 0;
    s.pos[3 * i] = (east ? -300 : 300) + rng.range(-400, 400);
    s.pos[3 * i + 1] = rng.range(-500, 500);
    s.pos[3 * i + 2] = 150 + rng.range(-20, 20);
    s.vel[3 * i] = east ? 12 : -12;
    s.vel[3 * i + 1] = rng.range(-2, 2);
  }
  return s;
}

/** A jittered grid at the desired spacing flying east (the benchmark's layout). */
function grid<S extends ConvoySwarm>(s: S): S {
  const rng = new Rng(s.n);
  const side = Math.ceil(Math.sqrt(s.n));
  for (let i = 0; i < s.n; i++) {
    s.pos[3 * i] = (i % side) * 80 + rng.range(-10, 10);
    s.pos[3 * i + 1] = Math.floor(i / side) * 80 + rng.range(-10, 10);
    s.pos[3 * i + 2] = 150 + rng.range(-5, 5);
    s.vel[3 * i] = 30 + rng.range(-3, 3);
    s.vel[3 * i + 1] = rng.range(-3, 3);
  }
  return s;
}

/** Indices where the two swarms' positions, velocities or accelerations differ in any bit. */
function differing(a: ConvoySwarm, b: ConvoySwarm): number {
  let count = 0;
  for (let k = 0; k < 3 * a.n; k++) {
    if (!Object.is(a.pos[k], b.pos[k]) || !Object.is(a.vel[k], b.vel[k]) || !Object.is(a.acceleration[k], b.acceleration[k])) count++;
  }
  return count;
}

const opened: ThreadedConvoySwarm[] = [];
const threaded = (options: ConvoySwarmOptions & { workers: number }): ThreadedConvoySwarm => {
  const s = new ThreadedConvoySwarm(options);
  opened.push(s);
  return s;
};
afterAll(async () => {
  await Promise.all(opened.map((s) => s.close()));
});

describe('ConvoySwarm lanes', () => {
  it('agree with the all-pairs step to rounding every step, for 2, 5 and 8 lanes', () => {
    const naive = crossing(new ConvoySwarm(base(240)));
    const laned = [2, 5, 8].map((lanes) => crossing(new ConvoySwarm({ ...base(240), lanes })));
    let worst = 0;
    for (let t = 0; t < 200; t++) {
      naive.step(0.02, true);
      for (const s of laned) {
        s.step(0.02);
        for (let k = 0; k < 3 * s.n; k++) worst = Math.max(worst, Math.abs(s.pos[k] - naive.pos[k]), Math.abs(s.vel[k] - naive.vel[k]), Math.abs(s.acceleration[k] - naive.acceleration[k]));
      }
    }
    expect(worst).toBeLessThan(1e-9);
    expect(laned[0].listBuilds).toBeGreaterThan(3);
  });

  it('one lane is the plain sweep and names a bad lane count', () => {
    const a = grid(new ConvoySwarm(base(500)));
    const b = grid(new ConvoySwarm({ ...base(500), lanes: 1 }));
    for (let t = 0; t < 20; t++) {
      a.step(0.02);
      b.step(0.02);
    }
    expect(differing(a, b)).toBe(0);
    expect(() => new ConvoySwarm({ ...base(3), lanes: 0 })).toThrow(/lanes must be an integer from 1 to 64, got 0/);
  });
});

describe('ThreadedConvoySwarm', () => {
  it('gives bit for bit what one thread gives with the same lanes, while the list is reused and rebuilt', () => {
    // one worker: by default 4 lanes per thread, so 8
    // 1,200 agents: steps long enough that the worker wakes before the caller has claimed every lane
    const one = crossing(new ConvoySwarm({ ...base(1200), lanes: 8 }));
    const two = crossing(threaded({ ...base(1200), workers: 1 }));
    let worst = 0;
    for (let t = 0; t < 80; t++) {
      one.step(0.02);
      two.step(0.02);
      worst = Math.max(worst, differing(one, two));
    }
    expect(worst).toBe(0);
    expect(two.lanesByWorkers).toBeGreaterThan(0); // the worker did take part
    expect(two.workerShare).toBeGreaterThan(0);
    expect(two.workerShare).toBeLessThan(1);
    expect(two.listBuilds).toBe(one.listBuilds);
    expect(two.listBuilds).toBeGreaterThan(2);
  });

  it('two workers over five lanes on a 3,000-agent grid match one thread with five lanes', () => {
    const one = grid(new ConvoySwarm({ ...base(3000), lanes: 5 }));
    const three = grid(threaded({ ...base(3000), workers: 2, lanes: 5 }));
    for (let t = 0; t < 60; t++) {
      one.step(0.02);
      three.step(0.02);
    }
    expect(differing(one, three)).toBe(0);
    expect(three.lanesByWorkers).toBeGreaterThan(0);
    // and it did fly: the convoy moved east by about 60 steps x 0.02 s x 30 m/s
    expect(three.pos[0]).toBeGreaterThan(20);
  });

  it('catches agents moved between steps, as the single-threaded swarm does', () => {
    const one = crossing(new ConvoySwarm({ ...base(240), lanes: 2 }));
    const two = crossing(threaded({ ...base(240), workers: 1, lanes: 2 }));
    for (let t = 0; t < 60; t++) {
      if (t % 20 === 10) {
        for (const s of [one, two]) {
          s.pos[3 * 7] = s.pos[3 * 8];
          s.pos[3 * 7 + 1] = s.pos[3 * 8 + 1] + 40;
        }
      }
      one.step(0.02);
      two.step(0.02);
    }
    expect(differing(one, two)).toBe(0);
  });

  it('names bad options and refuses to step after close()', async () => {
    expect(() => new ThreadedConvoySwarm({ ...base(3), workers: 0 })).toThrow(/workers must be an integer from 1 to 15, got 0/);
    expect(() => new ThreadedConvoySwarm({ ...base(3), workers: 2, lanes: 2 })).toThrow(/lanes must be at least workers \+ 1 \(3\), got 2/);
    const s = grid(new ThreadedConvoySwarm({ ...base(50), workers: 1 }));
    s.step(0.02);
    await s.close();
    expect(() => s.step(0.02)).toThrow(/step after close\(\)/);
  });

  it('does not keep a process alive that never closes it', () => {
    const module = fileURLToPath(new URL('../src/convoyThreads.ts', import.meta.url));
    const script = `
      import { ThreadedConvoySwarm } from ${JSON.stringify(module)};
      const s = new ThreadedConvoySwarm({ n: 400, workers: 1, params: { beta: 1, sigma: 250, spacing: 80, minSeparation: 30 }, route: [[0, 0, 150], [1e4, 0, 150]], speed: 40, maxAccel: 3, maxSpeed: 60 });
      for (let i = 0; i < 400; i++) { s.pos[3 * i] = (i % 20) * 80; s.pos[3 * i + 1] = Math.floor(i / 20) * 80; s.pos[3 * i + 2] = 150; }
      for (let t = 0; t < 20; t++) s.step(0.02);
      console.log('stepped', s.pos[0].toFixed(3));
    `;
    const run = spawnSync(process.execPath, ['--import', 'tsx', '--input-type=module', '-e', script], { encoding: 'utf8', timeout: 60_000 });
    expect(run.error).toBeUndefined(); // a timeout would be ETIMEDOUT here
    expect(run.stderr).toBe('');
    expect(run.stdout).toMatch(/^stepped \d+\.\d{3}\n$/);
    expect(run.status).toBe(0);
  });
});
