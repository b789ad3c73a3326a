import { describe, expect, it } from 'vitest';
import { DrawAges } from '../src/drawAge';

describe('DrawAges (publish-to-draw)', () => {
  it('records nothing until armed', () => {
    const d = new DrawAges();
    d.received(1, 1005);
    d.renderCalled();
    d.presented(2_000);
    d.arm();
    expect(d.disarm().drawn).toHaveLength(0);
  });

  it('ages a state from its publication to the first frame shown after the render call that took it in', () => {
    const d = new DrawAges();
    d.arm();
    d.received(10, 10005); // published at 10 s (hub clock)
    d.received(10.02, 10025);
    d.presented(10_050); // an animation frame before any render call: nothing is on screen yet
    d.renderCalled();
    d.received(10.04, 10045); // arrives after the render call: waits for the next one
    d.presented(10_090);
    d.renderCalled();
    d.presented(10_130);
    const { drawn, received } = d.disarm();
    expect([...drawn]).toEqual([90, 70, 90]);
    expect([...received]).toEqual([5, 5, 5]);
  });

  it('counts the states beyond its bounds instead of growing', () => {
    const d = new DrawAges();
    d.arm();
    for (let i = 0; i < (1 << 17) + 5; i++) d.received(1, 1005);
    expect(d.dropped).toBe(5);
    d.renderCalled();
    d.presented(1_500);
    const ages = d.disarm().drawn;
    expect(ages.length).toBe(1 << 17);
    expect(ages[0]).toBe(500);
    d.arm();
    expect(d.dropped).toBe(0);
  });
});
