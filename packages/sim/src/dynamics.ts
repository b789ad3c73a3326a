import type { Vec3 } from '@cam/protocol';
import {
  GRAVITY,
  type VehicleParams,
  lateralAccelLimit,
  maxClimb,
  maxDescent,
  wingborneFraction,
} from './vehicles';

// Point-mass translational dynamics. The horizontal acceleration is carried by the attitude: a
// forward acceleration f pitches the nose down (pitch = -atan(f / g)), a rightward acceleration r
// banks right (roll = atan(r / g), the coordinated-turn relation). The achieved acceleration follows
// the commanded one through a first-order lag of time constant `attitudeTau`, so velocity never
// jumps and vehicles bank into turns. Because acceleration is recovered from the attitude, the
// published state (position, velocity, attitude) is the complete dynamic state: a new owner
// continues exactly.
//
// Attitude convention: [roll, pitch, yaw] rad; roll > 0 = right side down, pitch > 0 = nose up,
// yaw = heading from east, counter-clockwise.

/** The mutable kinematic state one step updates. */
export interface Kinematics {
  position: Vec3;
  velocity: Vec3;
  attitude: Vec3;
}

/** What a controller asks of the vehicle for one step. */
export interface ControlOutput {
  /** Commanded acceleration, ENU m/s^2 (horizontal part ignored when `tilt` is set). */
  accel: Vec3;
  /** Desired heading, rad; NaN keeps the current heading. Wing-borne flight always heads along the track. */
  yaw: number;
  /** Attitude control: commanded [roll, pitch], rad; null for acceleration control. */
  tilt: [number, number] | null;
}

export function newControlOutput(): ControlOutput {
  return { accel: [0, 0, 0], yaw: NaN, tilt: null };
}

const TWO_PI = 2 * Math.PI;

/** Angle wrapped to (-pi, pi]. */
export function wrapAngle(a: number): number {
  let r = a % TWO_PI;
  if (r <= -Math.PI) r += TWO_PI;
  else if (r > Math.PI) r -= TWO_PI;
  return r;
}

const clamp = (x: number, lo: number, hi: number): number => (x < lo ? lo : x > hi ? hi : x);

/** Horizontal acceleration (east, north) the attitude produces. */
export function attitudeAcceleration(attitude: Vec3): [number, number] {
  const [roll, pitch, yaw] = attitude;
  const f = -GRAVITY * Math.tan(pitch);
  const r = GRAVITY * Math.tan(roll);
  const c = Math.cos(yaw);
  const s = Math.sin(yaw);
  return [f * c + r * s, f * s - r * c];
}

/**
 * Advances `k` by one step of `dt` seconds under the control `u`, honouring the vehicle's limits:
 * along-track / lateral / vertical acceleration, horizontal speed, climb and descent rates, yaw rate.
 * The ground (up = 0) stops descent.
 */
export function stepVehicle(p: Readonly<VehicleParams>, k: Kinematics, u: ControlOutput, dt: number): void {
  const v = k.velocity;
  const speedH = Math.hypot(v[0], v[1]);

  // Heading: wing-borne flight points along the track; otherwise the controller's choice.
  let yawTarget = u.yaw;
  if (wingborneFraction(p, speedH) > 0) yawTarget = Math.atan2(v[1], v[0]);
  let yaw = k.attitude[2];
  if (!Number.isNaN(yawTarget)) {
    const maxTurn = p.maxYawRate * dt;
    yaw = wrapAngle(yaw + clamp(wrapAngle(yawTarget - yaw), -maxTurn, maxTurn));
  }
  const c = Math.cos(yaw);
  const s = Math.sin(yaw);

  // Commanded horizontal acceleration in body axes (forward, right).
  let fCmd: number;
  let rCmd: number;
  if (u.tilt) {
    const roll = clamp(u.tilt[0], -p.maxTilt, p.maxTilt);
    const pitch = clamp(u.tilt[1], -p.maxTilt, p.maxTilt);
    fCmd = -GRAVITY * Math.tan(pitch);
    rCmd = GRAVITY * Math.tan(roll);
  } else {
    let ax = u.accel[0];
    let ay = u.accel[1];
    const latLimit = lateralAccelLimit(p, speedH);
    if (speedH > 0.5) {
      // Split along and across the track: braking, accelerating and turning have separate limits.
      const tx = v[0] / speedH;
      const ty = v[1] / speedH;
      const along = clamp(ax * tx + ay * ty, -p.maxDecel, p.maxAccel);
      let cx = ax - (ax * tx + ay * ty) * tx;
      let cy = ay - (ax * tx + ay * ty) * ty;
      const cross = Math.hypot(cx, cy);
      if (cross > latLimit) {
        cx *= latLimit / cross;
        cy *= latLimit / cross;
      }
      ax = along * tx + cx;
      ay = along * ty + cy;
    }
    // Total magnitude: from rest the along-track limit applies in any direction.
    const limit = speedH > 0.5 ? Math.max(p.maxAccel, p.maxDecel, latLimit) : p.maxAccel;
    const mag = Math.hypot(ax, ay);
    if (mag > limit) {
      ax *= limit / mag;
      ay *= limit / mag;
    }
    fCmd = ax * c + ay * s;
    rCmd = ax * s - ay * c;
    const maxA = GRAVITY * Math.tan(p.maxTilt);
    fCmd = clamp(fCmd, -maxA, maxA);
    rCmd = clamp(rCmd, -maxA, maxA);
  }

  // First-order response of the achieved acceleration (and so of the attitude), in body axes.
  const f0 = -GRAVITY * Math.tan(k.attitude[1]);
  const r0 = GRAVITY * Math.tan(k.attitude[0]);
  const alpha = 1 - Math.exp(-dt / p.attitudeTau);
  const f = f0 + alpha * (fCmd - f0);
  const r = r0 + alpha * (rCmd - r0);
  const roll = Math.atan(r / GRAVITY);
  const pitch = -Math.atan(f / GRAVITY);
  k.attitude[0] = roll;
  k.attitude[1] = pitch;
  k.attitude[2] = yaw;

  const ax = f * c + r * s;
  const ay = f * s - r * c;
  const az = clamp(u.accel[2], -p.maxVerticalAccel, p.maxVerticalAccel);

  // Semi-implicit Euler with speed limits.
  let vx = v[0] + ax * dt;
  let vy = v[1] + ay * dt;
  let vz = v[2] + az * dt;
  const newSpeedH = Math.hypot(vx, vy);
  if (newSpeedH > p.maxSpeed) {
    vx *= p.maxSpeed / newSpeedH;
    vy *= p.maxSpeed / newSpeedH;
  }
  vz = clamp(vz, -maxDescent(p, newSpeedH), maxClimb(p, newSpeedH));

  const pos = k.position;
  pos[0] += vx * dt;
  pos[1] += vy * dt;
  pos[2] += vz * dt;
  if (pos[2] < 0) {
    pos[2] = 0;
    if (vz < 0) vz = 0;
  }
  v[0] = vx;
  v[1] = vy;
  v[2] = vz;
}
