// startHub({ clock }) reaches the store, the hub, the hand-over and the SignalR layer. The one test of this folder that
// starts the real server (an ephemeral loopback port), because the option is startHub's.
import { afterEach, describe, expect, it } from 'vitest';
import { startHub, type RunningHub } from '../../../src/server';
import { ManualClock } from '../../../src/signalr/clock';
import { announcement } from './support/samples';

let hub: RunningHub | undefined;
afterEach(async () => {
  await hub?.close();
  hub = undefined;
});

describe('startHub({ clock })', () => {
  it('stamps states with the given clock and arms the hand-over timers on it', async () => {
    const clock = new ManualClock(42_000);
    hub = await startHub({ port: 0, host: '127.0.0.1', clock, handover: { graceMs: 500, retryMs: 250 } });
    expect(clock.pendingTimers).toBe(2); // the retry of held agents, and the /hub endpoint's keep-alive tick
    const claimed = await hub.cam.store.claimAgent(announcement('a1', 'tab-1'), { ownerId: 'tab-1', ownerKind: 'tab', connectionId: 'c1' });
    expect(claimed.ok && claimed.record.stateAt).toBe(42_000);
    await hub.cam.ownership.connectionClosed({ connectionId: 'c1', ownerId: 'tab-1', ownerKind: 'tab', protocol: 'json', since: 0 }, false);
    expect(clock.pendingTimers).toBe(3); // and the grace period of the lost owner
    await hub.close();
    expect(clock.pendingTimers).toBe(0);
  });
});
