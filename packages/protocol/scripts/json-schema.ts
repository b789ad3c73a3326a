import { z } from 'zod';
import { FrameBytes } from '../src/index';
import type { SchemaEntry } from './catalog';

// Turns one zod schema into a self-contained JSON Schema (draft 2020-12) document with zod's own export,
// then makes it pleasant to read and byte-stable: the root is the schema itself (not a $ref to it),
// keywords come in a fixed order, shared definitions are sorted by name.

export type JsonSchema = { [key: string]: JsonValue };
export type JsonValue = string | number | boolean | null | JsonValue[] | JsonSchema;

export const DIALECT = 'https://json-schema.org/draft/2020-12/schema';

/** Keyword order in the files; anything not listed follows in alphabetical order. */
const KEY_ORDER = [
  '$schema', '$id', 'title', 'description', '$ref', 'type', 'const', 'enum', 'default',
  'properties', 'required', 'additionalProperties', 'prefixItems', 'items', 'minItems', 'maxItems',
  'minLength', 'maxLength', 'pattern', 'minimum', 'exclusiveMinimum', 'maximum', 'exclusiveMaximum',
  'oneOf', 'anyOf', 'allOf', 'examples', '$defs',
];

/** Objects whose keys are names (field names, definition names) rather than keywords. */
const NAME_MAPS = new Set(['properties', '$defs']);

export function isObject(value: unknown): value is JsonSchema {
  return typeof value === 'object' && value !== null && !Array.isArray(value);
}

function orderKeys(keys: string[]): string[] {
  const rank = (k: string) => {
    const i = KEY_ORDER.indexOf(k);
    return i < 0 ? KEY_ORDER.length : i;
  };
  return [...keys].sort((a, b) => rank(a) - rank(b) || (a < b ? -1 : a > b ? 1 : 0));
}

/** Values kept verbatim: they are data, not schemas. */
const VERBATIM = new Set(['examples', 'default', 'const', 'enum']);

/** Rebuilds a schema with canonical key order; `properties` keep their declared order, `$defs` are sorted. */
export function canonical(value: JsonValue, key = ''): JsonValue {
  if (VERBATIM.has(key)) return value;
  if (Array.isArray(value)) return value.map((v) => canonical(v));
  if (!isObject(value)) return value;
  const out: JsonSchema = {};
  if (NAME_MAPS.has(key)) {
    const names = key === '$defs' ? [...Object.keys(value)].sort() : Object.keys(value);
    for (const name of names) out[name] = canonical(value[name]);
  } else {
    for (const k of orderKeys(Object.keys(value))) out[k] = canonical(value[k], k);
  }
  return out;
}

/** Replaces every `$ref` equal to `from` by `to`. */
function rewriteRefs(value: JsonValue, from: string, to: string): JsonValue {
  if (Array.isArray(value)) return value.map((v) => rewriteRefs(v, from, to));
  if (!isObject(value)) return value;
  const out: JsonSchema = {};
  for (const [key, v] of Object.entries(value)) out[key] = key === '$ref' && v === from ? to : rewriteRefs(v, from, to);
  return out;
}

/** zod names a root schema that carries an id as `{ $ref: '#/$defs/<id>' }`; lift it to the root. */
function hoistRoot(doc: JsonSchema): JsonSchema {
  const ref = doc.$ref;
  const defs = doc.$defs;
  if (typeof ref !== 'string' || !isObject(defs) || Object.keys(doc).some((k) => !['$schema', '$ref', '$defs'].includes(k))) return doc;
  const name = ref.replace('#/$defs/', '');
  const root = defs[name];
  if (!isObject(root)) return doc;
  const rest: JsonSchema = {};
  for (const [key, v] of Object.entries(defs)) if (key !== name) rest[key] = v;
  const lifted: JsonSchema = { $schema: doc.$schema ?? DIALECT, ...root };
  if (Object.keys(rest).length > 0) lifted.$defs = rest;
  return rewriteRefs(lifted, ref, '#') as JsonSchema;
}

/** The JSON Schema document of one entry, with its examples (parsed for output schemas, so defaults show). */
export function toJsonSchemaDocument(entry: SchemaEntry, examples: readonly unknown[]): JsonSchema {
  const exported = z.toJSONSchema(entry.schema, {
    target: 'draft-2020-12',
    io: entry.io,
    unrepresentable: 'any',
    // Frame bytes are bin in MessagePack; JSON Schema describes the JSON form, base64 text.
    override: (ctx) => {
      if (ctx.zodSchema !== FrameBytes) return;
      const json = ctx.jsonSchema as Record<string, unknown>;
      delete json.anyOf;
      json.type = 'string';
      json.contentEncoding = 'base64';
    },
  }) as JsonSchema;
  const doc = hoistRoot(exported);
  doc.title = entry.name;
  if (examples.length > 0) {
    doc.examples = examples.map((example) => (entry.io === 'output' ? entry.schema.parse(example) : example) as JsonValue);
  }
  return canonical(doc) as JsonSchema;
}

/** Serialization used for every generated JSON file: two-space indent, trailing newline. */
export function stringifyJson(value: unknown): string {
  return `${JSON.stringify(value, null, 2)}\n`;
}
