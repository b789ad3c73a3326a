import { describe, expect, it } from 'vitest';
import type { AgentState } from '@cam/protocol';
import { StateBatcher } from '../src/batcher';
import { estimateClock, measureClock } from '../src/clock';

const s = (id: string, seq: number): AgentState => ({
  id, seq, t: seq, position: [0, 0, 0], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold',
});

describe('StateBatcher', () => {
  it('sends the newest state per agent once per turn, in batches of at most maxBatch', async () => {
    const sent: AgentState[][] = [];
    const b = new StateBatcher((states) => sent.push(states), () => true, 2);
    b.add([s('a', 1), s('b', 1)]);
    b.add([s('a', 2), s('c', 1)]);
    expect(sent).toEqual([]);
    await Promise.resolve();
    expect(sent.map((batch) => batch.map((x) => `${x.id}${x.seq}`))).toEqual([['b1', 'a2'], ['c1']]);
  });

  it('keeps states while it cannot send and sends them on resume', async () => {
    const sent: AgentState[][] = [];
    let open = false;
    const b = new StateBatcher((states) => sent.push(states), () => open);
    b.add([s('a', 1)]);
    await Promise.resolve();
    b.add([s('a', 2)]);
    await Promise.resolve();
    expect(sent).toEqual([]);
    expect(b.size).toBe(1);
    open = true;
    b.resume();
    await Promise.resolve();
    expect(sent).toEqual([[s('a', 2)]]);
  });

  it('keeps at most `window` batches unconfirmed; later states wait, newest per agent, until the fence answers', async () => {
    const sent: string[][] = [];
    const fences: (() => void)[] = [];
    const confirm = () => new Promise<void>((resolve) => fences.push(resolve));
    const b = new StateBatcher((states) => sent.push(states.map((x) => `${x.id}${x.seq}`)), () => true, 1, { confirm, window: 2 });
    b.add([s('a', 1), s('b', 1), s('c', 1)]);
    await Promise.resolve();
    // Two batches out, one fence for them; c waits.
    expect(sent).toEqual([['a1'], ['b1']]);
    expect(b.inFlight).toBe(2);
    expect(fences).toHaveLength(1);
    b.add([s('c', 2), s('a', 2)]);
    await Promise.resolve();
    expect(sent).toHaveLength(2);
    expect(b.size).toBe(2);
    fences[0]();
    await new Promise((r) => setTimeout(r, 0));
    // The fence covered both: the newest c and a go, in the order they were last published.
    expect(sent.slice(2)).toEqual([['c2'], ['a2']]);
    expect(fences).toHaveLength(2);
    expect(b.inFlight).toBe(2);
    // A flush for another call sends everything, whatever the window.
    b.add([s('d', 1), s('e', 1)]);
    b.flush(true);
    expect(sent.slice(4)).toEqual([['d1'], ['e1']]);
    expect(b.inFlight).toBe(4);
    fences[1]();
    await new Promise((r) => setTimeout(r, 0));
    // d and e came after the second fence left: a third fence covers them.
    expect(b.inFlight).toBe(2);
    expect(fences).toHaveLength(3);
    fences[2]();
    await new Promise((r) => setTimeout(r, 0));
    expect(b.inFlight).toBe(0);
    expect(fences).toHaveLength(3);
  });

  it('forgets what was in flight when the connection fails, and sends on resume', async () => {
    const sent: string[][] = [];
    let fail: (e: Error) => void = () => undefined;
    const confirm = () => new Promise<void>((_, reject) => (fail = reject));
    const b = new StateBatcher((states) => sent.push(states.map((x) => `${x.id}${x.seq}`)), () => true, 1, { confirm, window: 1 });
    b.add([s('a', 1), s('b', 1)]);
    await Promise.resolve();
    expect(sent).toEqual([['a1']]);
    fail(new Error('closed'));
    await new Promise((r) => setTimeout(r, 0));
    expect(b.inFlight).toBe(0);
    b.resume();
    await Promise.resolve();
    expect(sent).toEqual([['a1'], ['b1']]);
  });
});

describe('hub clock estimate', () => {
  it('takes the median offset, so one slow round trip does not skew it', () => {
    const e = estimateClock([
      { sentAt: 0, hubTime: 1005, receivedAt: 10 },
      { sentAt: 100, hubTime: 1105, receivedAt: 110 },
      { sentAt: 200, hubTime: 1500, receivedAt: 600 }, // slow, asymmetric
    ]);
    expect(e.offset).toBe(1000);
    expect(e.roundTrip).toBe(10);
  });

  it('measures with the hub Time method against the local clock', async () => {
    let local = 0;
    const askHub = async () => {
      local += 2;
      const hub = local + 5000;
      local += 2;
      return hub;
    };
    const e = await measureClock(askHub, 5, () => local);
    expect(e.offset).toBe(5000);
    expect(e.roundTrip).toBe(4);
  });
});
