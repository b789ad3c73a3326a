import { z } from 'zod';
import { HubTime, Id, Vec3 } from './primitives';

// Conflict detection and resolution: what the conflict service announces each detection cycle.

const finite = () => z.number().refine(Number.isFinite, 'must be a finite number');
/**
 * A time that may be unbounded (the pair has no relative motion and stays inside the zone): null or
 * absent then. The hub reads null as absent (as for every optional field), so relayed advisories omit it.
 */
const OpenTime = finite().nullable().optional();

export const ConflictPairInfo = z.object({
  a: Id.describe('one agent of the pair (a < b in string order)'),
  b: Id.describe('the other agent'),
  tcpa: finite().describe('time to the horizontal closest point of approach, seconds from `t` (negative: already past)'),
  dcpa: z.number().nonnegative().describe('horizontal distance at the closest point of approach, metres'),
  tin: OpenTime.describe('time the pair enters the protected zone, seconds from `t`; null or absent when unbounded'),
  tout: OpenTime.describe('time the pair leaves the protected zone, seconds from `t`; null or absent when unbounded'),
  loss: z.boolean().describe('true when the pair is inside the protected zone now (a loss of separation)'),
}).describe('one predicted conflict between two agents');
export type ConflictPairInfo = z.infer<typeof ConflictPairInfo>;

export const ConflictResolution = z.object({
  agentId: Id.describe('the agent told to manoeuvre'),
  velocity: Vec3.describe('the resolution velocity it is commanded to fly, metres per second, local ENU'),
  delta: Vec3.describe('the change from its velocity now (the sum over its conflicts), metres per second, local ENU'),
  against: z.array(Id).describe('the agents it resolves against'),
}).describe('a resolution manoeuvre (Modified Voltage Potential), sent to the agent as an ordinary velocity command');
export type ConflictResolution = z.infer<typeof ConflictResolution>;

export const ConflictAdvisory = z.object({
  issuedBy: Id.describe('owner id of the conflict service'),
  t: HubTime.describe('hub time of the states the advisory was computed from'),
  rpz: z.number().positive().describe('protected zone radius, metres (horizontal)'),
  hpz: z.number().positive().describe('protected zone half-height, metres'),
  lookahead: z.number().positive().describe('projection horizon, seconds'),
  conflicts: z.array(ConflictPairInfo).max(100_000).describe('every pair in conflict within the lookahead, each once, sorted by (a, b)'),
  resolutions: z.array(ConflictResolution).max(100_000).describe('manoeuvres commanded this cycle (empty when resolution is off)'),
  resuming: z.array(Id).max(100_000).describe('agents whose conflicts are clear: they were sent back to their route this cycle'),
}).meta({ id: 'ConflictAdvisory', description: 'the conflict service\'s view of one detection cycle: predicted conflicts, losses of separation and the resolutions it commanded' });
export type ConflictAdvisory = z.infer<typeof ConflictAdvisory>;
