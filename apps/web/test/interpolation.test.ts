import { describe, expect, it } from 'vitest';
import { lerpAngle, newPose, Track, type Sample } from '../src/interpolation';

const at = (t: number, x: number, vx = 10): Sample => ({ t, p: [x, 0, 100], v: [vx, 0, 0], a: [0, 0, 0] });

describe('Track', () => {
  it('draws delayMs in the past, between the two states that bracket that instant', () => {
    const track = new Track(100);
    // Owner time t=0 arrives at local 1000 ms; 10 Hz updates, no jitter.
    for (let i = 0; i <= 5; i++) track.push(at(i * 0.1, i), 1000 + i * 100);
    const pose = newPose();
    expect(track.sample(1450, pose)).toBe(true); // owner time 0.35 s: halfway between x=3 and x=4
    expect(pose.p[0]).toBeCloseTo(3.5, 6);
    expect(track.sample(1300, pose)).toBe(true);
    expect(pose.p[0]).toBeCloseTo(2, 6);
  });

  it('extrapolates along the velocity past the newest state, for at most maxExtrapolateMs', () => {
    const track = new Track(100, 300);
    track.push(at(0, 0), 1000);
    track.push(at(0.1, 1), 1100);
    const pose = newPose();
    track.sample(1300, pose); // owner time 0.2 s: 0.1 s past the newest state at 10 m/s
    expect(pose.p[0]).toBeCloseTo(2, 6);
    track.sample(5000, pose); // long silence: capped at 0.3 s
    expect(pose.p[0]).toBeCloseTo(1 + 10 * 0.3, 6);
  });

  it('keeps the timeline of the fastest delivery: a late state does not drag the agent back', () => {
    const track = new Track(100);
    track.push(at(0, 0), 1000);
    track.push(at(0.1, 1), 1100);
    track.push(at(0.2, 2), 1450); // 250 ms late
    const pose = newPose();
    track.sample(1400, pose); // owner time 0.3 by the fastest offset: extrapolated from x=2
    expect(pose.p[0]).toBeCloseTo(3, 1); // the offset relaxes by 0.2 % of elapsed time: 2.99
  });

  it('drops states older than the newest, and starts over when the owner clock jumps', () => {
    const track = new Track(100);
    track.push(at(1, 10), 1000);
    track.push(at(0.9, 9), 1010);
    expect(track.size).toBe(1);
    track.push(at(50, 500), 1100); // a new owner with another clock
    expect(track.size).toBe(1);
    const pose = newPose();
    track.sample(1100, pose);
    expect(pose.p[0]).toBe(500);
  });

  it('keeps at most eight states', () => {
    const track = new Track(100);
    for (let i = 0; i < 20; i++) track.push(at(i * 0.1, i), 1000 + i * 100);
    expect(track.size).toBe(8);
    expect(track.latest()?.p[0]).toBe(19);
  });
});

describe('lerpAngle', () => {
  it('turns the short way across ±π', () => {
    expect(lerpAngle(3.0, -3.0, 0.5)).toBeCloseTo(Math.PI, 2);
    expect(lerpAngle(-3.0, 3.0, 0.5)).toBeCloseTo(-Math.PI, 2);
    expect(lerpAngle(0, 1, 0.25)).toBeCloseTo(0.25, 9);
  });

  it('says when its pose stays put until the next state (one state, or extrapolation at its limit) and counts states taken in', () => {
    const track = new Track(100, 300);
    expect(track.settled(0)).toBe(true);
    track.push(at(0, 0), 1000);
    expect(track.settled(1000)).toBe(true); // a single state is drawn as is
    const r = track.revision;
    track.push(at(0.1, 1), 1100);
    expect(track.revision).toBe(r + 1);
    expect(track.settled(1150)).toBe(false); // between the two states
    expect(track.settled(1100 + 100 + 299)).toBe(false); // still extrapolating
    expect(track.settled(1100 + 100 + 300)).toBe(true);
    track.push(at(0.05, 0.5), 1200); // out of order: dropped, nothing to redraw
    expect(track.revision).toBe(r + 1);
  });
});
