import type { Region } from '@cam/protocol';

// The region this tab asks states for, following the camera: a vertical cylinder around the point
// the camera looks at, wide enough for what can be seen from there, full rate near that point and
// 1 Hz beyond. Changes are debounced: UpdateRegion goes out once the view has settled for DEBOUNCE_MS
// and moved by more than a tenth of the radius (or zoomed by more than a fifth).

export const DEBOUNCE_MS = 400;
const MIN_RADIUS_M = 4_000;
const MAX_RADIUS_M = 30_000;
const CEILING_M = 3_000;

export interface Vec { x: number; y: number; z: number }

/** The region for a camera at `eye` looking at `target` (scene coordinates are ENU metres). */
export function regionFor(target: Vec, eye: Vec): Region {
  const distance = Math.hypot(eye.x - target.x, eye.y - target.y, eye.z - target.z);
  const radius = Math.min(MAX_RADIUS_M, Math.max(MIN_RADIUS_M, 4 * distance));
  return {
    kind: 'circle',
    center: [target.x, target.y],
    radius,
    floor: -500,
    ceiling: CEILING_M,
    focus: [target.x, target.y, Math.max(-500, Math.min(CEILING_M, target.z))],
    fullRateWithin: Math.max(2_000, 2 * distance),
  };
}

export class ViewRegion {
  private sent: Extract<Region, { kind: 'circle' }> | undefined;
  private pending: Extract<Region, { kind: 'circle' }> | undefined;
  private since = 0;
  private busy = false;

  constructor(private readonly send: (region: Region) => Promise<void>) {}

  /** Forgets what was sent (a new connection subscribed with its own region). */
  reset(region: Region | undefined): void {
    this.sent = region?.kind === 'circle' ? region : undefined;
    this.pending = undefined;
  }

  /** Called every frame with the camera; sends at most one UpdateRegion at a time. */
  view(target: Vec, eye: Vec, nowMs: number): void {
    const next = regionFor(target, eye) as Extract<Region, { kind: 'circle' }>;
    if (!this.sent || moved(this.sent, next)) {
      if (!this.pending || moved(this.pending, next)) this.since = nowMs;
      this.pending = next;
    } else {
      this.pending = undefined;
    }
    if (!this.pending || this.busy || nowMs - this.since < DEBOUNCE_MS) return;
    const region = this.pending;
    this.pending = undefined;
    this.busy = true;
    this.send(region)
      .then(() => (this.sent = region))
      .catch(() => undefined)
      .finally(() => (this.busy = false));
  }
}

function moved(a: Extract<Region, { kind: 'circle' }>, b: Extract<Region, { kind: 'circle' }>): boolean {
  const shift = Math.hypot(a.center[0] - b.center[0], a.center[1] - b.center[1]);
  return shift > a.radius / 10 || Math.abs(a.radius - b.radius) > a.radius / 5;
}
