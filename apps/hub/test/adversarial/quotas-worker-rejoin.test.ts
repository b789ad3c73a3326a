// A worker the hub closes (here aborted from the hub's side, as a client timeout or a queue overflow
// would) connects again by itself and takes back the agents the hub held for it. Real hub, real
// sockets, the worker in its own process.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { RunningHub } from '../../src/server';
import { announcement, connect, startHandoverHub, startWorker, until, type WorkerProcess } from '../services/worker/helpers';

/** The hub's connection of an owner, if it has one (its session). */
async function connectionOf(hub: RunningHub, ownerId: string): Promise<string | undefined> {
  return (await hub.cam.store.listSessions()).find((s) => s.ownerId === ownerId)?.connectionId;
}

describe('a worker closed by the hub', () => {
  let hub: RunningHub;
  let worker: WorkerProcess;

  beforeAll(async () => {
    hub = await startHandoverHub({ graceMs: 0, retryMs: 200 });
    worker = await startWorker(hub, 'worker-rejoin', 10);
  }, 30_000);

  afterAll(async () => {
    await worker?.stop();
    await hub?.close();
  });

  it('reconnects with the same ownerId and flies its agents again; a bystander tab is untouched', async () => {
    const bystander = await connect(hub, 'tab-bystander');
    await bystander.announce(announcement('by-1', 'tab-bystander', [0, 0, 50]));
    const tab = await connect(hub, 'tab-gone');
    for (const id of ['r1', 'r2', 'r3']) await tab.announce(announcement(id, 'tab-gone', [10, 0, 50]));
    await tab.close();
    const ownedBy = async (connectionId: string | undefined) => {
      for (const id of ['r1', 'r2', 'r3']) if ((await hub.cam.store.getAgent(id))?.connectionId !== connectionId) return false;
      return connectionId !== undefined;
    };
    const first = await connectionOf(hub, 'worker-rejoin');
    await until(() => ownedBy(first), 10_000, 'the worker adopted the tab’s agents');

    hub.cam.context.abort(first!, 'closed by the hub (as a client timeout would)');

    let second: string | undefined;
    await until(
      async () => {
        second = await connectionOf(hub, 'worker-rejoin');
        return second !== undefined && second !== first && (await ownedBy(second));
      },
      15_000,
      'the worker connected again and took its agents back',
    );
    for (const id of ['r1', 'r2', 'r3']) expect((await hub.cam.store.getAgent(id))!.ownerId).toBe('worker-rejoin');
    // It flies them: their states move on under the new connection.
    const seq = (await hub.cam.store.getAgent('r1'))!.state.seq;
    await until(async () => (await hub.cam.store.getAgent('r1'))!.state.seq > seq, 10_000, 'states from the worker again');
    expect(worker.output()).toContain('connecting again');
    expect(hub.handover!.heldCount()).toBe(0);
    expect((await hub.cam.store.getAgent('by-1'))!.ownerId).toBe('tab-bystander');
    expect(typeof (await bystander.hubTime())).toBe('number');
    await bystander.close();
  }, 30_000);
});
