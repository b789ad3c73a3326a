// The hub's children get tokens that expire: a child still running before its token expires is
// started again with a freshly minted one, so it never reconnects with an expired token. Real child
// processes (a tiny node program that prints the token it was given and keeps running).
import { afterEach, describe, expect, it } from 'vitest';
import { renewBefore, supervise, type Supervised } from '../../src/children/index';
import { until } from '../cam/helpers';

const CHILD = ['-e', "process.stdout.write('token ' + process.env.CAM_TOKEN + '\\n'); setInterval(() => {}, 1000);"];

describe('child token renewal', () => {
  let supervised: Supervised | undefined;

  afterEach(async () => {
    await supervised?.stop();
    supervised = undefined;
  });

  it('renews a 30-day token a day before it expires, a short one a tenth of its life before', () => {
    const day = 24 * 3600 * 1000;
    expect(renewBefore(30 * day)).toBe(29 * day);
    expect(renewBefore(1000)).toBe(900);
  });

  it('starts a child again with a fresh token once it has run renewAfterMs, and only then', async () => {
    let minted = 0;
    const pids: number[] = [];
    const logs: string[] = [];
    supervised = supervise({
      name: 'token child',
      args: CHILD,
      env: async () => ({ CAM_TOKEN: `t${++minted}` }),
      renewAfterMs: 1_500,
      restartMs: 50,
      log: (m) => logs.push(m),
    });
    await until(() => supervised!.process?.pid !== undefined, 10_000, 'the first launch');
    pids.push(supervised.process!.pid!);
    expect(minted).toBe(1);
    await until(() => minted >= 2 && supervised!.process?.pid !== pids[0], 15_000, 'the renewal');
    pids.push(supervised.process!.pid!);
    expect(new Set(pids).size).toBe(2);
    expect(logs.some((m) => /token child ran 2 s; starting it again with a fresh token/.test(m))).toBe(true);
    // The renewal is not reported as a crash.
    expect(logs.some((m) => /exited/.test(m))).toBe(false);
  }, 30_000);
});
