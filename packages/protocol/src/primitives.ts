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
  alt: finite().optional().describe('metres above the WGS84 ellipsoid; default 0'),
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
