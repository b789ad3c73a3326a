import { z } from 'zod';
import { Command, ConvoyPlan, FlightMode, Id, Vec3, VehicleType, validate } from '@cam/protocol';

// Input checks at the AgentHost boundary. Errors name the operation, the field and the problem,
// e.g. "spawn: position.1: must be a finite number".

export const SpawnSpecSchema = z.object({
  id: Id,
  type: VehicleType,
  position: Vec3,
  velocity: Vec3.optional(),
  yaw: z.number().refine(Number.isFinite, 'must be a finite number').optional(),
  mode: FlightMode.optional(),
});

export function check<S extends z.ZodType>(what: string, schema: S, value: unknown): z.infer<S> {
  const result = validate(what, schema, value);
  if (!result.ok) throw new Error(result.error);
  return result.value;
}

export const checkCommand = (agentId: string, command: unknown): Command =>
  check(`command for agent '${agentId}'`, Command, command);

export const checkPlan = (plan: unknown): ConvoyPlan => check('setConvoy', ConvoyPlan, plan);
