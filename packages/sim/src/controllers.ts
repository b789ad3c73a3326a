import type { Vec3 } from '@cam/protocol';
import type { ControlOutput, Kinematics } from './dynamics';
import { type VehicleParams, lateralAccelLimit, maxClimb, maxDescent } from './vehicles';

// Controllers: each turns a goal into a ControlOutput for stepVehicle. One per Command kind:
// hold (station keeping), velocity, attitude, waypoints, take-off, land (convoy lives in convoy.ts).
// Outer loops shape a desired velocity that can always be stopped within the vehicle's limits
// (v = sqrt(2 a d)); the inner velocity loop is proportional.

const clamp = (x: number, lo: number, hi: number): number => (x < lo ? lo : x > hi ? hi : x);

/** Braking used for planning, m/s^2: half the vehicle's capability, leaving margin for the attitude lag. */
function planningDecel(p: Readonly<VehicleParams>): number {
  return 0.5 * Math.min(p.maxDecel, p.maxVerticalAccel);
}

/** Velocity loop: acceleration towards the desired velocity; heading along it when moving. */
export function velocityControl(
  p: Readonly<VehicleParams>,
  k: Kinematics,
  vx: number,
  vy: number,
  vz: number,
  out: ControlOutput,
): void {
  const v = k.velocity;
  out.accel[0] = p.velocityGain * (vx - v[0]);
  out.accel[1] = p.velocityGain * (vy - v[1]);
  out.accel[2] = p.verticalGain * (vz - v[2]);
  out.yaw = Math.hypot(vx, vy) > 1 ? Math.atan2(vy, vx) : NaN;
  out.tilt = null;
}

/**
 * Flies towards `target` at up to `speed`, arriving with `endSpeed` (0 = stop there). The climb or
 * descent limit scales the whole velocity so the path stays straight.
 */
export function goTowards(
  p: Readonly<VehicleParams>,
  k: Kinematics,
  target: Vec3,
  speed: number,
  endSpeed: number,
  out: ControlOutput,
): void {
  const pos = k.position;
  const dx = target[0] - pos[0];
  const dy = target[1] - pos[1];
  const dz = target[2] - pos[2];
  const dist = Math.hypot(dx, dy, dz);
  if (dist < 1e-9) {
    velocityControl(p, k, 0, 0, 0, out);
    return;
  }
  const a = planningDecel(p);
  let s = Math.min(speed, Math.sqrt(endSpeed * endSpeed + 2 * a * dist));
  if (endSpeed === 0) s = Math.min(s, p.positionGain * dist);
  let vx = (dx / dist) * s;
  let vy = (dy / dist) * s;
  let vz = (dz / dist) * s;
  const sh = Math.hypot(vx, vy);
  const up = maxClimb(p, sh);
  const down = maxDescent(p, sh);
  const scale = vz > up ? up / vz : vz < -down ? -down / vz : 1;
  vx *= scale;
  vy *= scale;
  vz *= scale;
  velocityControl(p, k, vx, vy, vz, out);
  // Keep the heading while creeping the last metres (no spinning over the target).
  if (sh * scale < 1) out.yaw = NaN;
}

/** Station keeping at `target`. */
export function holdControl(p: Readonly<VehicleParams>, k: Kinematics, target: Vec3, out: ControlOutput): void {
  goTowards(p, k, target, p.cruiseSpeed, 0, out);
}

/** Attitude control: the commanded roll and pitch are flown directly, with a climb rate. */
export function attitudeControl(
  p: Readonly<VehicleParams>,
  k: Kinematics,
  attitude: Vec3,
  climbRate: number,
  out: ControlOutput,
): void {
  out.tilt = [attitude[0], attitude[1]];
  out.yaw = attitude[2];
  out.accel[0] = 0;
  out.accel[1] = 0;
  out.accel[2] = p.verticalGain * (climbRate - k.velocity[2]);
}

/** Take-off: climb vertically to `altitude`, holding still horizontally. Returns true when there. */
export function takeoffControl(p: Readonly<VehicleParams>, k: Kinematics, altitude: number, out: ControlOutput): boolean {
  const dz = altitude - k.position[2];
  const vz = clamp(
    Math.sign(dz) * Math.min(Math.sqrt(2 * planningDecel(p) * Math.abs(dz)), p.positionGain * Math.abs(dz) + 0.2),
    -maxDescent(p, 0),
    maxClimb(p, 0),
  );
  velocityControl(p, k, 0, 0, vz, out);
  out.yaw = NaN;
  return Math.abs(dz) < 0.3 && Math.abs(k.velocity[2]) < 0.3;
}

/** Landing: stop horizontally, descend, slowing to `landingSpeed` near the ground. */
export function landControl(p: Readonly<VehicleParams>, k: Kinematics, out: ControlOutput): void {
  const h = Math.max(0, k.position[2]);
  // A slow exponential flare (gain a quarter of the velocity loop's) so the loop keeps up and
  // touches down at `landingSpeed`.
  const vz = -clamp(Math.min(Math.sqrt(2 * planningDecel(p) * h), 0.25 * p.verticalGain * h), p.landingSpeed, maxDescent(p, 0));
  velocityControl(p, k, 0, 0, vz, out);
  out.yaw = NaN;
}

/** Progress of a waypoint flight: which waypoint is next. */
export interface WaypointProgress {
  index: number;
}

export interface WaypointGoal {
  waypoints: readonly Vec3[];
  tolerance: number;
  speed: number;
  loop: boolean;
}

/**
 * Waypoint control: flies the list in order, switching to the next waypoint inside `tolerance`.
 * It slows before a waypoint by as much as the turn there needs (the lateral acceleration limit over
 * an arc inside the tolerance) and stops at the last one. Returns true when the last is reached.
 */
export function waypointControl(
  p: Readonly<VehicleParams>,
  k: Kinematics,
  goal: WaypointGoal,
  progress: WaypointProgress,
  out: ControlOutput,
): boolean {
  const wps = goal.waypoints;
  const pos = k.position;
  // Skip every waypoint already inside the tolerance (at most one lap).
  for (let guard = 0; guard < wps.length; guard++) {
    const w = wps[progress.index];
    if (Math.hypot(w[0] - pos[0], w[1] - pos[1], w[2] - pos[2]) > goal.tolerance) break;
    if (progress.index + 1 < wps.length) progress.index++;
    else if (goal.loop && wps.length > 1) progress.index = 0;
    else {
      holdControl(p, k, w, out);
      return true;
    }
  }
  const i = progress.index;
  const target = wps[i];
  const last = !goal.loop && i === wps.length - 1;
  let endSpeed = 0;
  if (!last) {
    const next = wps[(i + 1) % wps.length];
    const prev: readonly number[] = pos;
    const ax = target[0] - prev[0];
    const ay = target[1] - prev[1];
    const az = target[2] - prev[2];
    const bx = next[0] - target[0];
    const by = next[1] - target[1];
    const bz = next[2] - target[2];
    const na = Math.hypot(ax, ay, az);
    const nb = Math.hypot(bx, by, bz);
    const cosTurn = na > 1e-9 && nb > 1e-9 ? (ax * bx + ay * by + az * bz) / (na * nb) : 1;
    const bend = 1 - cosTurn; // 0 straight on, 2 turning back
    endSpeed = bend < 1e-6 ? goal.speed : Math.min(goal.speed, Math.sqrt((2 * lateralAccelLimit(p, 0) * goal.tolerance) / bend));
  }
  goTowards(p, k, target, goal.speed, endSpeed, out);
  return false;
}
