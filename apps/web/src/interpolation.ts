// Smooth motion from sparse states. Each agent keeps its last few states, stamped with the
// owner's simulation time. The owner's clock is mapped onto ours with the smallest observed
// (arrival - sent) offset, which tracks the fastest delivery and ignores jitter; we then draw
// the agent `delayMs` in the past, between the two states that bracket that instant, and only
// extrapolate along the velocity (for at most `maxExtrapolateMs`) when no newer state is there.

export interface Sample {
  t: number; // owner simulation time, seconds
  p: [number, number, number];
  v: [number, number, number];
  a: [number, number, number]; // roll, pitch, yaw
}

export interface Pose {
  p: [number, number, number];
  v: [number, number, number];
  a: [number, number, number];
}

const CAPACITY = 8;
/** The offset estimate may grow this fast (ms per ms) so that a slowed owner clock is followed. */
const OFFSET_RELAX = 0.002;
/** A jump of the owner's clock beyond this (new owner, restarted sim) resets the track. */
const RESET_MS = 1_500;

export class Track {
  private readonly samples: Sample[] = [];
  private offsetMs = Number.NaN;
  private lastArrival = 0;
  /** Bumped whenever a state is taken in (or the track restarts): a drawer compares it to skip unchanged agents. */
  revision = 0;

  constructor(
    readonly delayMs: number,
    readonly maxExtrapolateMs = 500,
  ) {}

  get size(): number {
    return this.samples.length;
  }

  latest(): Sample | undefined {
    return this.samples[this.samples.length - 1];
  }

  /**
   * Adds a state from columns (a compact frame: vectors 3 per state at `3 * i`) without making an
   * object: once the track is full, the oldest sample's object is reused.
   */
  pushColumns(t: number, p: ArrayLike<number>, v: ArrayLike<number>, a: ArrayLike<number>, i: number, arrivalMs: number): void {
    const k = 3 * i;
    const spare = this.samples.length >= CAPACITY ? this.samples[0] : undefined;
    const s: Sample = spare ?? { t: 0, p: [0, 0, 0], v: [0, 0, 0], a: [0, 0, 0] };
    const last = this.latest();
    if (spare && last && t <= last.t && t >= last.t - RESET_MS / 1000) return; // out of order: dropped as push() would
    if (spare) this.samples.shift();
    s.t = t;
    s.p[0] = p[k]; s.p[1] = p[k + 1]; s.p[2] = p[k + 2];
    s.v[0] = v[k]; s.v[1] = v[k + 1]; s.v[2] = v[k + 2];
    s.a[0] = a[k]; s.a[1] = a[k + 1]; s.a[2] = a[k + 2];
    this.push(s, arrivalMs);
  }

  /** Adds a state received at local time `arrivalMs`. Out-of-order states are dropped. */
  push(sample: Sample, arrivalMs: number): void {
    const last = this.latest();
    const offset = arrivalMs - sample.t * 1000;
    if (last && (sample.t < last.t - RESET_MS / 1000 || Math.abs(offset - this.offsetMs) > RESET_MS + this.delayMs)) {
      this.samples.length = 0; // the owner's clock jumped: start over rather than glide
      this.offsetMs = Number.NaN;
    } else if (last && sample.t <= last.t) {
      return;
    }
    if (Number.isNaN(this.offsetMs)) this.offsetMs = offset;
    else {
      const relaxed = this.offsetMs + (arrivalMs - this.lastArrival) * OFFSET_RELAX;
      this.offsetMs = Math.min(relaxed, offset);
    }
    this.lastArrival = arrivalMs;
    this.revision++;
    this.samples.push(sample);
    if (this.samples.length > CAPACITY) this.samples.shift();
  }

  /**
   * True when the pose drawn at `nowMs` stays the same until the next state arrives: a single state,
   * or extrapolation already at its limit. A drawer need not sample the track again until then.
   */
  settled(nowMs: number): boolean {
    const n = this.samples.length;
    if (n <= 1) return true;
    const t = (nowMs - this.offsetMs - this.delayMs) / 1000;
    return t >= this.samples[n - 1].t + this.maxExtrapolateMs / 1000;
  }

  /** Writes the pose to draw at local time `nowMs` into `out`; false if there is no state yet. */
  sample(nowMs: number, out: Pose): boolean {
    const n = this.samples.length;
    if (n === 0) return false;
    const t = (nowMs - this.offsetMs - this.delayMs) / 1000;
    const first = this.samples[0];
    if (n === 1 || t <= first.t) {
      const s = t <= first.t ? first : this.samples[n - 1];
      copy(s, out);
      return true;
    }
    const last = this.samples[n - 1];
    if (t >= last.t) {
      const dt = Math.min(t - last.t, this.maxExtrapolateMs / 1000);
      for (let k = 0; k < 3; k++) {
        out.p[k] = last.p[k] + last.v[k] * dt;
        out.v[k] = last.v[k];
        out.a[k] = last.a[k];
      }
      return true;
    }
    let i = n - 2;
    while (i > 0 && this.samples[i].t > t) i--;
    const s0 = this.samples[i];
    const s1 = this.samples[i + 1];
    const f = (t - s0.t) / (s1.t - s0.t);
    for (let k = 0; k < 3; k++) {
      out.p[k] = s0.p[k] + (s1.p[k] - s0.p[k]) * f;
      out.v[k] = s0.v[k] + (s1.v[k] - s0.v[k]) * f;
      out.a[k] = lerpAngle(s0.a[k], s1.a[k], f);
    }
    return true;
  }
}

function copy(s: Sample, out: Pose): void {
  for (let k = 0; k < 3; k++) {
    out.p[k] = s.p[k];
    out.v[k] = s.v[k];
    out.a[k] = s.a[k];
  }
}

/** Interpolates angles the short way round. */
export function lerpAngle(a: number, b: number, f: number): number {
  let d = (b - a) % (2 * Math.PI);
  if (d > Math.PI) d -= 2 * Math.PI;
  else if (d < -Math.PI) d += 2 * Math.PI;
  return a + d * f;
}

export function newPose(): Pose {
  return { p: [0, 0, 0], v: [0, 0, 0], a: [0, 0, 0] };
}
