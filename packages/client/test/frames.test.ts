import { describe, expect, it } from 'vitest';
import { DEFAULT_WORLD, encodeStateFrame, type AgentAnnouncement, type AgentState, type WorldSnapshot } from '@cam/protocol';
import { StateFrames } from '../src/frames';

// The handle -> id map of compact frames at a subscriber: handles come from snapshots and
// announcements, a removal forgets its agent's handle (a hub gives it to another agent later, in that
// agent's announcement), and a frame of another handle space is ignored.

const SPACE = 77;

function state(id: string, seq: number): AgentState {
  return { id, seq, t: seq, position: [1, 2, 3], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' };
}

function announced(id: string, handle: number): AgentAnnouncement {
  return { id, type: 'quadrotor', ownerId: 'o', ownerKind: 'tab', name: id, state: state(id, 0), handle };
}

function snapshot(entries: [string, number][], handleSpace = SPACE): WorldSnapshot {
  return {
    world: DEFAULT_WORLD,
    hubTime: 0,
    handleSpace,
    agents: entries.map(([id, handle]) => ({ announcement: announced(id, handle), state: state(id, 0), epoch: 1, handle })),
    zones: [],
    convoys: [],
    operations: [],
  };
}

/** The ids a frame of these (handle, id) states decodes to. */
function idsOf(frames: StateFrames, states: [number, string][]): (string | undefined)[] {
  const handles = new Map(states.map(([h, id]) => [id, h]));
  const frame = frames.decode(encodeStateFrame(states.map(([, id], i) => state(id, i)), (id) => handles.get(id)!, SPACE, 0))!;
  return Array.from({ length: frame.count }, (_, i) => frame.idOf(i));
}

describe('StateFrames handles', () => {
  it('forgets a removed agent’s handle, and names the handle by the agent announced with it next', () => {
    const frames = new StateFrames();
    frames.snapshot(snapshot([['a', 1], ['b', 2]]));
    frames.announced(announced('c', 3));
    expect(frames.size).toBe(3);
    expect(idsOf(frames, [[1, 'a'], [3, 'c']])).toEqual(['a', 'c']);

    frames.removed({ id: 'a' });
    expect(frames.idOf(1)).toBeUndefined();
    expect(frames.size).toBe(2);
    // A frame still naming the handle (none should) is not attributed to the removed agent.
    expect(idsOf(frames, [[1, 'a']])).toEqual([undefined]);
    frames.removed({ id: 'a' }); // again, or an agent never known: nothing happens
    frames.removed({ id: 'zz' });
    expect(frames.size).toBe(2);

    frames.announced(announced('d', 1));
    expect(idsOf(frames, [[1, 'd'], [2, 'b']])).toEqual(['d', 'b']);
    expect(frames.size).toBe(3);
  });

  it('keeps one handle per id and one id per handle, whatever order snapshots and announcements come in', () => {
    const frames = new StateFrames();
    frames.snapshot(snapshot([['a', 1]]));
    // A handle taken over by another agent without the client hearing of the removal (it did not subscribe to AgentRemoved).
    frames.announced(announced('b', 1));
    expect(frames.idOf(1)).toBe('b');
    expect(frames.size).toBe(1);
    frames.removed({ id: 'a' }); // a late removal of the old holder leaves the new one
    expect(frames.idOf(1)).toBe('b');
    // An id announced again with another handle: the old handle names nobody.
    frames.announced(announced('b', 5));
    expect([frames.idOf(1), frames.idOf(5), frames.size]).toEqual([undefined, 'b', 1]);
    frames.removed({ id: 'b' });
    expect([frames.idOf(5), frames.size]).toEqual([undefined, 0]);
  });

  it('starts afresh on a snapshot of another handle space, and ignores frames of any other', () => {
    const frames = new StateFrames();
    frames.snapshot(snapshot([['a', 1]]));
    frames.snapshot(snapshot([['x', 4]], SPACE + 1));
    expect([frames.idOf(1), frames.idOf(4), frames.size]).toEqual([undefined, 'x', 1]);
    expect(frames.decode(encodeStateFrame([state('x', 1)], () => 4, SPACE, 0))).toBeUndefined();
    expect(frames.foreign).toBe(1);
  });
});
