import { z } from 'zod';

// Building blocks shared by every topic. Units are part of the contract: metres, seconds, radians.

/** Identifiers: agents, owners, zones, convoys, operations. Short, printable, no whitespace. */
export const Id = z
  .string()
  .min(1)
  .max(128)
  .regex(/^[A-Za-z0-9._:@-]+$/, 'must contain only letters, digits and . _ : @ -')
  .meta({ id: 'Id', description: 'Identifier: 1-128 characters of letters, digits and . _ : @ -' });
export type Id = z.infer<typeof Id>;

const finite = () => z.number().refine(Number.isFinite, 'must be a finite number');

/** A vector in the local ENU frame around the world origin: [east, north, up]. */
export const Vec3 = z
  .tuple([finite(), finite(), finite()])
  .meta({ id: 'Vec3', description: '[east, north, up] in the local ENU frame around the world origin' });
export type Vec3 = z.infer<typeof Vec3>;

// Physical ranges: anything outside them is a bug or an attack, never a vehicle. They bound what the
// hub stores and re-broadcasts (a position of 1e300 would poison every receiver's maths).
/** |east|, |north| of an ENU position, metres. */
export const MAX_HORIZONTAL_M = 1_000_000;
/** Lowest and highest ENU up of a position (and GeoPoint altitude), metres. */
export const MIN_ALTITUDE_M = -500;
export const MAX_ALTITUDE_M = 100_000;
/** |component| of a velocity, metres per second. */
export const MAX_SPEED_MPS = 1_000;

const horizontal = () => finite().min(-MAX_HORIZONTAL_M).max(MAX_HORIZONTAL_M);

/** A position in the local ENU frame: |east|, |north| <= 1e6 m, up in -500..100,000 m. */
export const Position = z
  .tuple([horizontal(), horizontal(), finite().min(MIN_ALTITUDE_M).max(MAX_ALTITUDE_M)])
  .meta({
    id: 'Position',
    description: `[east, north, up] metres in the local ENU frame; |east|, |north| <= ${MAX_HORIZONTAL_M}, up in ${MIN_ALTITUDE_M}..${MAX_ALTITUDE_M}`,
  });
export type Position = z.infer<typeof Position>;

/** A velocity in the local ENU frame: every component within +-1,000 m/s. */
export const Velocity = z
  .tuple([finite().min(-MAX_SPEED_MPS).max(MAX_SPEED_MPS), finite().min(-MAX_SPEED_MPS).max(MAX_SPEED_MPS), finite().min(-MAX_SPEED_MPS).max(MAX_SPEED_MPS)])
  .meta({ id: 'Velocity', description: `[east, north, up] metres per second in the local ENU frame; each component within +-${MAX_SPEED_MPS}` });
export type Velocity = z.infer<typeof Velocity>;

/** Euler angles [roll, pitch, yaw] in radians; yaw is the heading measured from east, counter-clockwise. */
export const Attitude = z
  .tuple([finite(), finite(), finite()])
  .meta({ id: 'Attitude', description: '[roll, pitch, yaw] in radians; yaw 0 = facing east, counter-clockwise positive' });
export type Attitude = z.infer<typeof Attitude>;

export const Latitude = z.number().min(-90).max(90).describe('WGS84 latitude, degrees');
export const Longitude = z.number().min(-180).max(180).describe('WGS84 longitude, degrees');

/** A point on Earth. Altitude is metres above the WGS84 ellipsoid. */
export const GeoPoint = z.object({
  lat: Latitude,
  lon: Longitude,
  alt: finite().min(MIN_ALTITUDE_M).max(MAX_ALTITUDE_M).optional().describe(`metres above the WGS84 ellipsoid, ${MIN_ALTITUDE_M}..${MAX_ALTITUDE_M}; default 0`),
}).meta({ id: 'GeoPoint', description: 'a point on Earth (WGS84)' });
export type GeoPoint = z.infer<typeof GeoPoint>;

/** A geographic area: a circle (centre, radius) or a simple polygon (at least 3 vertices). */
export const GeoArea = z.discriminatedUnion('kind', [
  z.object({
    kind: z.literal('circle'),
    center: GeoPoint,
    radius: z.number().positive().max(50_000).describe('metres'),
  }),
  z.object({
    kind: z.literal('polygon'),
    points: z.array(GeoPoint).min(3).max(256).describe('vertices in order, not closed'),
  }),
]).meta({ id: 'GeoArea', description: 'a circle (kind "circle": center, radius) or a simple polygon (kind "polygon": points)' });
export type GeoArea = z.infer<typeof GeoArea>;

/** Vehicle types the simulation knows. */
export const VehicleType = z.enum(['vtol', 'quadrotor']).meta({ id: 'VehicleType', description: 'vtol = VTOL air taxi; quadrotor = small multirotor' });
export type VehicleType = z.infer<typeof VehicleType>;

/** Who owns an agent: a browser tab, the headless worker, a service, a bridge, a replay, or another external program. */
export const OwnerKind = z.enum(['tab', 'worker', 'service', 'bridge', 'external', 'replay']).meta({
  id: 'OwnerKind',
  description: 'tab = browser tab; worker = headless worker; service = convoy/SAR service; bridge = DDS bridge; external = any other program; replay = `cam replay` publishing a recording',
});
export type OwnerKind = z.infer<typeof OwnerKind>;

/** The controller an agent is under. */
export const FlightMode = z.enum(['landed', 'takeoff', 'hold', 'waypoint', 'velocity', 'attitude', 'land', 'convoy']).meta({
  id: 'FlightMode',
  description: 'the controller the agent is under (landed: on the ground, no command)',
});
export type FlightMode = z.infer<typeof FlightMode>;

/** Milliseconds since the Unix epoch on the hub's clock. */
export const HubTime = z.number().int().nonnegative().meta({ id: 'HubTime', description: 'milliseconds since the Unix epoch, hub clock' });
