// Valid values for a hub method's argument, generated from the JSON Schema that zod exports for it,
// so every method and field of packages/protocol is covered without a hand-written sample per
// method, and a field added to a schema is fuzzed the day it is added. Numbers stay in modest,
// physical ranges (metres, seconds) so a value that is valid today stays valid when ranges tighten.
import { z } from 'zod';

export type Rand = () => number;
type Schema = { [key: string]: unknown };

export const pick = <T,>(r: Rand, xs: readonly T[]): T => xs[Math.floor(r() * xs.length)];
export const int = (r: Rand, lo: number, hi: number): number => lo + Math.floor(r() * (hi - lo + 1));

/** Where generated identifiers come from: a small shared pool, so calls meet each other's agents. */
export interface IdSource {
  id(r: Rand): string;
}

const ALPHABET = [...'abcdefghijklmnopqrstuvwxyz0123456789'];

const cache = new WeakMap<z.ZodType, Schema>();

export function jsonSchemaOf(schema: z.ZodType): Schema {
  let json = cache.get(schema);
  if (!json) {
    json = z.toJSONSchema(schema, { io: 'input', unrepresentable: 'any' }) as Schema;
    cache.set(schema, json);
  }
  return json;
}

/** A value that the schema accepts (checked by the caller with the zod schema itself). */
export function validValue(schema: z.ZodType, r: Rand, ids: IdSource): unknown {
  const root = jsonSchemaOf(schema);
  const defs = (root.$defs ?? {}) as Record<string, Schema>;
  return gen(root, r, ids, defs, 0);
}

function gen(s: Schema, r: Rand, ids: IdSource, defs: Record<string, Schema>, depth: number): unknown {
  if (typeof s.$ref === 'string') {
    const name = s.$ref.replace('#/$defs/', '');
    if (name === 'Id') return ids.id(r);
    const target = defs[name];
    if (!target) throw new Error(`unresolved $ref ${s.$ref}`);
    return gen(target, r, ids, defs, depth);
  }
  if ('const' in s) return s.const;
  if (Array.isArray(s.enum)) return pick(r, s.enum);
  const alternatives = (s.oneOf ?? s.anyOf) as Schema[] | undefined;
  if (alternatives) return gen(pick(r, alternatives), r, ids, defs, depth + 1);
  switch (s.type) {
    case 'object': {
      const props = (s.properties ?? {}) as Record<string, Schema>;
      const required = new Set((s.required ?? []) as string[]);
      const out: Record<string, unknown> = {};
      for (const [key, sub] of Object.entries(props)) {
        if (required.has(key) || (depth < 6 && r() < 0.5)) out[key] = gen(sub, r, ids, defs, depth + 1);
      }
      return out;
    }
    case 'array': {
      if (Array.isArray(s.prefixItems)) return (s.prefixItems as Schema[]).map((p) => gen(p, r, ids, defs, depth + 1));
      const min = (s.minItems as number | undefined) ?? 0;
      const max = Math.min((s.maxItems as number | undefined) ?? Infinity, min + 3);
      const items = (s.items ?? {}) as Schema;
      return Array.from({ length: int(r, min, max) }, () => gen(items, r, ids, defs, depth + 1));
    }
    case 'string': {
      const min = (s.minLength as number | undefined) ?? 0;
      const max = Math.min((s.maxLength as number | undefined) ?? 40, Math.max(min, 24));
      const n = int(r, Math.max(min, 1), Math.max(min, max));
      return Array.from({ length: n }, () => pick(r, ALPHABET)).join('');
    }
    case 'integer':
    case 'number': {
      const lo = Math.max(bound(s, 'minimum', 'exclusiveMinimum', 1), -2_000);
      const hi = Math.min(bound(s, 'maximum', 'exclusiveMaximum', -1), lo + 2_000, 2_000);
      const x = lo + r() * (hi - lo);
      return s.type === 'integer' ? Math.min(Math.ceil(x), Math.floor(hi)) : Math.round(x * 1000) / 1000;
    }
    case 'boolean':
      return r() < 0.5;
    case 'null':
      return null;
    default:
      return null; // an unconstrained value ({}): anything goes
  }
}

/** The inclusive bound of a number schema (an exclusive one is nudged inwards). */
function bound(s: Schema, inclusive: string, exclusive: string, inwards: number): number {
  if (typeof s[inclusive] === 'number') return s[inclusive] as number;
  if (typeof s[exclusive] === 'number') return (s[exclusive] as number) + inwards * 0.001;
  return inwards > 0 ? -Infinity : Infinity;
}
