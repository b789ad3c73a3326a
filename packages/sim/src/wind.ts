import type { Vec3 } from '@cam/protocol';
import { type ControlOutput, type Kinematics, stepVehicle } from './dynamics';
import { Rng } from './rng';
import type { VehicleParams } from './vehicles';

// A wind field and air-relative flight. The field is a pure function of position and time built from
// a small spec, so every owner that has the spec (tabs, workers, the headless runner) computes the
// same wind at the same place and tick: results stay deterministic.
//
//   w(p, t) = steady * (max(z, 1) / refAltitude)^shear                 (power-law profile; shear 0 = uniform)
//           + sum_k a_k d_k sin(kappa_k . p_h - omega_k t + phi_k)     (seeded gust modes, horizontal)
//
// Each gust mode has a random horizontal direction d_k, a wave vector kappa_k of random direction and
// length 2 pi / wavelength, angular frequency 2 pi / period (each scaled by a seeded factor 0.5-1.5),
// a random phase, and amplitude `gusts.amplitude * sqrt(2 / modes)` so the gust's rms speed is about
// `gusts.amplitude`.
//
// Air-relative dynamics: a vehicle's own dynamics and limits act on its velocity relative to the air;
// the ground velocity is that plus the wind. Controllers keep working on ground-relative errors, so a
// hold fights the wind by flying into it at the wind's speed (and drifts when the wind is faster than
// the vehicle), a waypoint leg corrects for drift, and a wing-borne VTOL crabs (it heads along its air
// track). The point mass has no drag: a steady wind needs no tilt, a changing one does.

export interface WindSpec {
  /** Steady wind at `refAltitude`, m/s ENU. */
  steady: Vec3;
  /** Height of the steady value, m (default 10). */
  refAltitude?: number;
  /** Power-law exponent of the speed profile with height (default 0: the same at all heights). */
  shear?: number;
  gusts?: {
    /** Rms gust speed, m/s. */
    amplitude: number;
    /** Typical gust period, s (default 8). */
    period?: number;
    /** Typical gust wavelength, m (default 400). */
    wavelength?: number;
    /** Number of modes (default 6). */
    modes?: number;
    seed: number;
  };
}

export class WindField {
  private readonly steady: Vec3;
  private readonly ref: number;
  private readonly shear: number;
  /** Per mode: ax, ay (amplitude times direction), kx, ky, omega, phase. */
  private readonly modes: Float64Array;
  private readonly count: number;

  constructor(readonly spec: Readonly<WindSpec>) {
    const bad = (field: string, v: unknown) => new Error(`wind: ${field} must be a finite number${field.includes('amplitude') ? ' >= 0' : ' > 0'}, got ${String(v)}`);
    spec.steady.forEach((v, i) => {
      if (!Number.isFinite(v)) throw new Error(`wind: steady.${i} must be a finite number, got ${v}`);
    });
    this.steady = [spec.steady[0], spec.steady[1], spec.steady[2]];
    this.ref = spec.refAltitude ?? 10;
    this.shear = spec.shear ?? 0;
    if (!(this.ref > 0) || !Number.isFinite(this.ref)) throw bad('refAltitude', this.ref);
    if (!Number.isFinite(this.shear) || this.shear < 0 || this.shear > 1) throw new Error(`wind: shear must be in [0, 1], got ${this.shear}`);
    const g = spec.gusts;
    this.count = g ? (g.modes ?? 6) : 0;
    this.modes = new Float64Array(6 * this.count);
    if (g) {
      if (!(g.amplitude >= 0) || !Number.isFinite(g.amplitude)) throw bad('gusts.amplitude', g.amplitude);
      const period = g.period ?? 8;
      const wavelength = g.wavelength ?? 400;
      if (!(period > 0)) throw bad('gusts.period', period);
      if (!(wavelength > 0)) throw bad('gusts.wavelength', wavelength);
      if (!Number.isInteger(this.count) || this.count < 1 || this.count > 64) throw new Error(`wind: gusts.modes must be an integer from 1 to 64, got ${this.count}`);
      const rng = new Rng(g.seed);
      const a = g.amplitude * Math.sqrt(2 / this.count);
      for (let k = 0; k < this.count; k++) {
        const dir = rng.range(0, 2 * Math.PI);
        const waveDir = rng.range(0, 2 * Math.PI);
        const kappa = (2 * Math.PI) / (wavelength * rng.range(0.5, 1.5));
        const omega = (2 * Math.PI) / (period * rng.range(0.5, 1.5));
        const o = 6 * k;
        this.modes[o] = a * Math.cos(dir);
        this.modes[o + 1] = a * Math.sin(dir);
        this.modes[o + 2] = kappa * Math.cos(waveDir);
        this.modes[o + 3] = kappa * Math.sin(waveDir);
        this.modes[o + 4] = omega;
        this.modes[o + 5] = rng.range(0, 2 * Math.PI);
      }
    }
  }

  /** The wind at position p and time t (s), written into out (m/s ENU) and returned. */
  at(p: ArrayLike<number>, t: number, out: Float64Array = new Float64Array(3)): Float64Array {
    const scale = this.shear === 0 ? 1 : (Math.max(p[2], 1) / this.ref) ** this.shear;
    let x = this.steady[0] * scale;
    let y = this.steady[1] * scale;
    const m = this.modes;
    for (let k = 0; k < this.count; k++) {
      const o = 6 * k;
      const s = Math.sin(m[o + 2] * p[0] + m[o + 3] * p[1] - m[o + 4] * t + m[o + 5]);
      x += m[o] * s;
      y += m[o + 1] * s;
    }
    out[0] = x;
    out[1] = y;
    out[2] = this.steady[2];
    return out;
  }
}

/**
 * One step of `stepVehicle` relative to the air moving at `wind` (m/s ENU): the velocity in `k` is
 * ground-relative before and after; the vehicle's limits apply to its airspeed.
 */
export function stepVehicleInWind(p: Readonly<VehicleParams>, k: Kinematics, u: ControlOutput, dt: number, wind: ArrayLike<number>): void {
  const v = k.velocity;
  v[0] -= wind[0];
  v[1] -= wind[1];
  v[2] -= wind[2];
  stepVehicle(p, k, u, dt);
  const onGround = k.position[2] <= 0;
  k.position[0] += wind[0] * dt;
  k.position[1] += wind[1] * dt;
  k.position[2] = Math.max(0, k.position[2] + wind[2] * dt);
  v[0] += wind[0];
  v[1] += wind[1];
  v[2] = onGround && v[2] + wind[2] < 0 ? 0 : v[2] + wind[2];
}
