import { validate, type TopicName } from '@cam/protocol';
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
export function parse<S extends z.ZodType>(topic: TopicName | 'Hello' | 'Subscription', schema: S, value: unknown): z.infer<S> {
  const result = validate(topic, schema, dropNulls(value));
  if (!result.ok) throw new CamError('invalid', result.error);
  return result.value;
}
