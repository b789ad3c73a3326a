// Approximate outlines of the San Francisco waterfront around Oracle Park, in local ENU metres
// (x east, y north) around the world origin at the ballpark. Hand-traced to read as the place:
// the bay to the east, McCovey Cove and Mission Creek cutting west between the ballpark and
// Mission Bay, land to the west. Not survey data.

export type Pt = readonly [number, number];

/** Everything west of the shoreline, with McCovey Cove and Mission Creek as an inlet. */
export const LAND: Pt[] = [
  [-6000, 6000],
  [-1400, 3200],
  [-900, 2600],
  [-600, 2250],
  [-387, 1876], // Ferry Building
  [-150, 1500],
  [114, 1043], // Bay Bridge landing
  [150, 600],
  [165, 250],
  [135, 100],
  [140, -55], // ballpark's right-field corner, where the cove opens
  [70, -105],
  [-30, -145],
  [-106, -172], // Lefty O'Doul Bridge (3rd St)
  [-370, -330], // 4th St
  [-600, -560],
  [-760, -850], // head of Mission Creek
  [-735, -890],
  [-580, -610],
  [-350, -385],
  [-100, -225],
  [40, -212],
  [200, -240], // Pier 48's root
  [212, -600],
  [202, -955],
  [114, -1510],
  [170, -2400],
  [300, -3200],
  [-6000, -6000],
];

/** Piers and the ballpark's promenade that reach into the bay. */
export const PIERS: { center: Pt; size: Pt; angle: number }[] = [
  { center: [300, -275], size: [220, 55], angle: 0 }, // Pier 48
  { center: [320, -470], size: [250, 90], angle: 0 }, // Pier 50
  { center: [255, 300], size: [170, 60], angle: 0.05 }, // Pier 40
  { center: [250, 700], size: [180, 45], angle: 0.1 }, // Pier 30-32
  { center: [150, 1330], size: [150, 40], angle: 0.6 },
  { center: [-260, 1950], size: [40, 220], angle: 0.75 }, // Ferry Building pier
];

/** Yerba Buena Island, for the skyline across the bay. */
export const ISLANDS: { center: Pt; radius: number }[] = [{ center: [2300, 3550], radius: 520 }];

/** Bay Bridge western span, from the Embarcadero towards Yerba Buena Island. */
export const BRIDGE: { from: Pt; to: Pt } = { from: [60, 1080], to: [1900, 3300] };

/** Ballpark layout: home plate and the direction of centre field (radians from east, CCW). */
export const BALLPARK = { home: [-70, 75] as Pt, centerFieldAngle: -0.62, fence: 115 };

export function pointInPolygon(x: number, y: number, poly: readonly Pt[]): boolean {
  let inside = false;
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
    const [xi, yi] = poly[i];
    const [xj, yj] = poly[j];
    if (yi > y !== yj > y && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

/** True where the ground is dry land (not the bay, the cove or the creek). */
export function isLand(x: number, y: number): boolean {
  return pointInPolygon(x, y, LAND);
}
