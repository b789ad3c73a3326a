import type { z } from 'zod';

/** Result of checking an inbound message against its schema. */
export type Validation<T> = { ok: true; value: T } | { ok: false; error: string };

/**
 * Checks `value` against `schema` and, on failure, names the topic, the field path and the problem:
 * `AgentState: position.2: must be a finite number`. Only the first few issues are listed.
 */
export function validate<S extends z.ZodType>(topic: string, schema: S, value: unknown): Validation<z.infer<S>> {
  const result = schema.safeParse(value);
  if (result.success) return { ok: true, value: result.data };
  const issues = result.error.issues.slice(0, 3).map((issue) => {
    const path = issue.path.length > 0 ? issue.path.map(String).join('.') : '(message)';
    return `${path}: ${issue.message}`;
  });
  return { ok: false, error: `${topic}: ${issues.join('; ')}` };
}
