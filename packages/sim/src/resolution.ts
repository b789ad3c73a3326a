// Modified Voltage Potential (MVP) conflict resolution, the method of BlueSky's MVP resolver: for a
// conflict between ownship and an intruder, the velocity change that pushes the predicted closest
// point of approach out to the edge of the (slightly enlarged) protected zone by the time of CPA.
// A vehicle sums these over all its conflicts.
//
// Horizontally, with r = p_int - p_own, v = v_int - v_own and tcpa as in conflicts.ts, the
// intruder sits at d = r + v tcpa relative to ownship at CPA. Moving ownship's velocity by dv moves
// that point by -dv tcpa, so dv = -(R - |d|) d^ / |tcpa| brings it to distance R = rpz * resofach.
// Outside the zone the push is along d, but the miss distance that matters is the tangent to the
// zone seen from now; BlueSky corrects for that with the factor
//   erratum = cos(asin(R / |r|) - asin(|d| / |r|)), push = R / erratum - |d|.
// Head-on (|d| below 1 m) the push goes to the right of the line between the two, so two vehicles
// resolving the same conflict both turn right and separate.
//
// Vertically, the height gap at CPA is dz + dw t (t = max(tcpa, tin)); when it is inside
// H = hpz * resofacv, ownship's climb rate changes by -(H - |gap|) sign(gap) / t. A gap of exactly 0
// is split by `tieUp`: one of the two climbs, the other descends.

export type ResolutionMode = 'horizontal' | 'vertical' | 'both';

export interface MvpParams {
  rpz: number;
  hpz: number;
  /** Enlargement of the zone the resolution aims at (BlueSky's resofach / resofacv). */
  resofach: number;
  resofacv: number;
  mode: ResolutionMode;
  /** Shortest time the push is spread over, s: a pair at or past CPA is still pushed, not infinitely hard. */
  minTime: number;
}

export const DEFAULT_MVP: Readonly<MvpParams> = { rpz: 30, hpz: 10, resofach: 1.1, resofacv: 1.1, mode: 'horizontal', minTime: 1 };

/**
 * Adds ownship's MVP velocity change for one conflict to out[0..2] (ENU m/s).
 * r, v: intruder minus ownship (position m, velocity m/s); tcpa, tin as the detector gives them.
 */
export function addMvpDelta(
  p: Readonly<MvpParams>,
  rx: number, ry: number, rz: number,
  vx: number, vy: number, vz: number,
  tcpa: number, tin: number,
  tieUp: boolean,
  out: Float64Array,
): void {
  const t = Math.max(Math.abs(tcpa), p.minTime);
  if (p.mode !== 'vertical') {
    const R = p.rpz * p.resofach;
    let dx = rx + vx * tcpa;
    let dy = ry + vy * tcpa;
    let dabs = Math.hypot(dx, dy);
    const dist = Math.hypot(rx, ry);
    if (dabs < 1) {
      // Head-on: push to the right of the line of sight (for ownship, the intruder appears on the left).
      const n = dist > 1e-9 ? dist : 1;
      dx = dist > 1e-9 ? -ry / n : 0;
      dy = dist > 1e-9 ? rx / n : 1;
      dabs = 1;
    }
    let push = R - dabs;
    if (R < dist && dabs < dist) {
      const erratum = Math.cos(Math.asin(R / dist) - Math.asin(dabs / dist));
      push = R / erratum - dabs;
    }
    if (push > 0) {
      out[0] -= (push * dx) / (dabs * t);
      out[1] -= (push * dy) / (dabs * t);
    }
  }
  if (p.mode !== 'horizontal') {
    const H = p.hpz * p.resofacv;
    const tv = Math.max(tcpa, Number.isFinite(tin) ? tin : 0, p.minTime);
    const gap = rz + vz * tv;
    const need = H - Math.abs(gap);
    if (need > 0) {
      const sign = gap > 0 ? 1 : gap < 0 ? -1 : tieUp ? -1 : 1;
      out[2] -= (sign * need) / tv;
    }
  }
}

/** Clamps a velocity to a horizontal speed and a climb/descent rate (in place). */
export function clampVelocity(v: Float64Array | number[], maxHorizontal: number, maxClimb: number, maxDescent: number): void {
  const h = Math.hypot(v[0], v[1]);
  if (h > maxHorizontal) {
    v[0] *= maxHorizontal / h;
    v[1] *= maxHorizontal / h;
  }
  if (v[2] > maxClimb) v[2] = maxClimb;
  if (v[2] < -maxDescent) v[2] = -maxDescent;
}
