import { AgentState, AgentStateBatch, isPlainAgentState, isPlainAgentStateList, validate, type TopicName } from '@cam/protocol';
import type { z } from 'zod';
import { CamError } from './errors';

// Checks every inbound argument against its schema before anything else looks at it.

/**
 * Absent optional fields arrive as null from several clients (MessagePack encoders, .NET, Python);
 * the schemas say "absent", so null-valued keys are dropped. Mutates the freshly decoded value.
 */
export function dropNulls(value: unknown): unknown {
  if (Array.isArray(value)) {
    for (const item of value) if (item !== null && typeof item === 'object') dropNulls(item);
  } else if (value !== null && typeof value === 'object') {
    const record = value as Record<string, unknown>;
    for (const key in record) {
      const item = record[key];
      if (item === null) delete record[key];
      else if (typeof item === 'object') dropNulls(item);
    }
  }
  return value;
}

/** The parsed value, or a CamError `<topic>: <field path>: <problem>`. */
export function parse<S extends z.ZodType>(topic: TopicName | 'Hello' | 'Subscription' | 'ReleaseAgents', schema: S, value: unknown): z.infer<S> {
  const result = validate(topic, schema, dropNulls(value));
  if (!result.ok) throw new CamError('invalid', result.error);
  return result.value;
}

/** A state: plain valid ones pass without a copy; anything else goes through the schema. */
export function parseState(value: unknown): AgentState {
  return isPlainAgentState(value) ? value : parse('AgentState', AgentState, value);
}

/** A batch of states, the hot path: same fast check per state, schema on anything unusual. */
export function parseStateBatch(value: unknown): AgentStateBatch {
  if (typeof value === 'object' && value !== null) {
    const batch = value as Record<string, unknown>;
    let keys = 0;
    for (const _ in batch) keys++;
    if (keys === 1 && isPlainAgentStateList(batch.states)) return batch as AgentStateBatch;
  }
  return parse('AgentStateBatch', AgentStateBatch, value);
}
