import { describe, expect, it } from 'vitest';
import { isLand } from '../src/scene/geography';

// The waterfront reads as the place: the ballpark on land at the origin, the bay to the east,
// McCovey Cove and Mission Creek between the ballpark and Mission Bay.
describe('waterfront outline', () => {
  it('puts the ballpark on land and the bay east of it', () => {
    expect(isLand(0, 0)).toBe(true);
    expect(isLand(-70, 75)).toBe(true); // home plate
    expect(isLand(600, 0)).toBe(false);
    expect(isLand(800, 1500)).toBe(false);
  });

  it('cuts McCovey Cove and Mission Creek south of the ballpark', () => {
    expect(isLand(60, -150)).toBe(false); // the cove
    expect(isLand(-300, -310)).toBe(false); // the creek near 4th Street
    expect(isLand(0, -600)).toBe(true); // Mission Bay
    expect(isLand(-1500, 500)).toBe(true); // South of Market
  });
});
