import type { VehicleType } from '@cam/protocol';

// Vehicle models: limits and response times of a point-mass vehicle whose attitude follows the
// commanded acceleration. Units: metres, seconds, radians.
//
// A VTOL air taxi flies thrust-borne like a multirotor up to `hoverSpeed`, is fully wing-borne from
// `wingborneSpeed`, and blends its limits linearly in between (the transition). Wing-borne, its turn
// rate is set by bank angle (lateral acceleration g * tan(maxBank)) and it climbs and cruises faster.

/** Standard gravity, m/s^2. */
export const GRAVITY = 9.80665;

export interface VehicleParams {
  type: VehicleType;
  /** Maximum horizontal speed, m/s. */
  maxSpeed: number;
  /** Horizontal speed up to which the vehicle is thrust-borne, m/s (Infinity: always thrust-borne). */
  hoverSpeed: number;
  /** Horizontal speed from which the vehicle is fully wing-borne, m/s (Infinity: never). */
  wingborneSpeed: number;
  /** Maximum along-track acceleration, m/s^2. */
  maxAccel: number;
  /** Maximum along-track deceleration, m/s^2. */
  maxDecel: number;
  /** Maximum lateral (cross-track) acceleration while thrust-borne, m/s^2. */
  hoverLateralAccel: number;
  /** Maximum bank angle while wing-borne, rad; lateral acceleration limit is g * tan(maxBank). */
  maxBank: number;
  /** Maximum tilt (roll or pitch) of the attitude, rad. */
  maxTilt: number;
  /** Maximum vertical acceleration, m/s^2. */
  maxVerticalAccel: number;
  /** Maximum climb rate thrust-borne / wing-borne, m/s. */
  maxClimbHover: number;
  maxClimbCruise: number;
  /** Maximum descent rate thrust-borne / wing-borne, m/s (positive number). */
  maxDescentHover: number;
  maxDescentCruise: number;
  /** Time constant of the attitude (and so horizontal acceleration) response, s. */
  attitudeTau: number;
  /** Maximum yaw rate, rad/s. */
  maxYawRate: number;
  /** Velocity-loop gain of the controllers, 1/s (horizontal, vertical). */
  velocityGain: number;
  verticalGain: number;
  /** Position-loop gain of the controllers, 1/s. */
  positionGain: number;
  /** Default waypoint cruise speed, m/s. */
  cruiseSpeed: number;
  /** Default waypoint arrival radius, m. */
  arrivalTolerance: number;
  /** Final descent rate of a landing, m/s. */
  landingSpeed: number;
}

const deg = (d: number): number => (d * Math.PI) / 180;

/** A small quadrotor (SAR drone class, ~2 kg). Always thrust-borne. */
export const QUADROTOR: Readonly<VehicleParams> = Object.freeze({
  type: 'quadrotor',
  maxSpeed: 16,
  hoverSpeed: Infinity,
  wingborneSpeed: Infinity,
  maxAccel: 4,
  maxDecel: 5,
  hoverLateralAccel: 5,
  maxBank: deg(35),
  maxTilt: deg(35),
  maxVerticalAccel: 3,
  maxClimbHover: 5,
  maxClimbCruise: 5,
  maxDescentHover: 3,
  maxDescentCruise: 3,
  attitudeTau: 0.15,
  maxYawRate: deg(120),
  velocityGain: 1.6,
  verticalGain: 1.5,
  positionGain: 0.8,
  cruiseSpeed: 10,
  arrivalTolerance: 1.5,
  landingSpeed: 0.5,
});

/** A lift-plus-cruise / tilt-rotor VTOL air taxi (~2,000 kg class). */
export const VTOL: Readonly<VehicleParams> = Object.freeze({
  type: 'vtol',
  maxSpeed: 75,
  hoverSpeed: 15,
  wingborneSpeed: 35,
  maxAccel: 2.5,
  maxDecel: 3,
  hoverLateralAccel: 2,
  maxBank: deg(30),
  maxTilt: deg(30),
  maxVerticalAccel: 2,
  maxClimbHover: 4,
  maxClimbCruise: 7.5,
  maxDescentHover: 2.5,
  maxDescentCruise: 5,
  attitudeTau: 0.4,
  maxYawRate: deg(30),
  velocityGain: 0.7,
  verticalGain: 0.8,
  positionGain: 0.35,
  cruiseSpeed: 50,
  arrivalTolerance: 10,
  landingSpeed: 0.5,
});

export const VEHICLES: Readonly<Record<VehicleType, Readonly<VehicleParams>>> = Object.freeze({
  quadrotor: QUADROTOR,
  vtol: VTOL,
});

export function vehicleParams(type: VehicleType): Readonly<VehicleParams> {
  const params = VEHICLES[type];
  if (!params) throw new Error(`vehicle type: unknown '${String(type)}', expected 'vtol' or 'quadrotor'`);
  return params;
}

/** 0 while thrust-borne, 1 when fully wing-borne, linear in the transition. */
export function wingborneFraction(p: Readonly<VehicleParams>, horizontalSpeed: number): number {
  if (!Number.isFinite(p.wingborneSpeed) || horizontalSpeed <= p.hoverSpeed) return 0;
  if (horizontalSpeed >= p.wingborneSpeed) return 1;
  return (horizontalSpeed - p.hoverSpeed) / (p.wingborneSpeed - p.hoverSpeed);
}

/** Lateral acceleration limit at a horizontal speed, m/s^2. */
export function lateralAccelLimit(p: Readonly<VehicleParams>, horizontalSpeed: number): number {
  const w = wingborneFraction(p, horizontalSpeed);
  return p.hoverLateralAccel + w * (GRAVITY * Math.tan(p.maxBank) - p.hoverLateralAccel);
}

/** Limit on the magnitude of horizontal acceleration at a horizontal speed, m/s^2. */
export function horizontalAccelLimit(p: Readonly<VehicleParams>, horizontalSpeed: number): number {
  return Math.max(p.maxAccel, p.maxDecel, lateralAccelLimit(p, horizontalSpeed));
}

export function maxClimb(p: Readonly<VehicleParams>, horizontalSpeed: number): number {
  const w = wingborneFraction(p, horizontalSpeed);
  return p.maxClimbHover + w * (p.maxClimbCruise - p.maxClimbHover);
}

export function maxDescent(p: Readonly<VehicleParams>, horizontalSpeed: number): number {
  const w = wingborneFraction(p, horizontalSpeed);
  return p.maxDescentHover + w * (p.maxDescentCruise - p.maxDescentHover);
}

/** Radius of the tightest level turn at a horizontal speed, m. */
export function minTurnRadius(p: Readonly<VehicleParams>, horizontalSpeed: number): number {
  return (horizontalSpeed * horizontalSpeed) / lateralAccelLimit(p, horizontalSpeed);
}
