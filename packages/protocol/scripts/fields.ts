import { isObject } from './json-schema';
import type { JsonSchema, JsonValue } from './json-schema';

// Reads an exported JSON Schema back as rows of a field table for the docs: path, type, required, meaning.
// Named shared types ($defs) are linked, not expanded; the docs describe each once.

export interface FieldRow {
  path: string;
  type: string;
  required: boolean;
  description: string;
}

const MAX_SAFE = Number.MAX_SAFE_INTEGER;

/** Markdown anchor of a shared type's heading. */
export function anchor(name: string): string {
  return name.toLowerCase().replace(/[^a-z0-9-]/g, '');
}

function refName(ref: string): string | null {
  return ref.startsWith('#/$defs/') ? ref.slice('#/$defs/'.length) : null;
}

function asSchema(value: JsonValue | undefined): JsonSchema {
  return isObject(value) ? value : {};
}

/** Type text: `number`, `[number, number, number]`, `Id[]`, `"circle"`, `"a" | "b"`, links to shared types. */
export function typeText(node: JsonSchema, rootTitle = ''): string {
  if (typeof node.$ref === 'string') {
    if (node.$ref === '#') return rootTitle;
    const name = refName(node.$ref);
    return name ? `[${name}](#${anchor(name)})` : node.$ref;
  }
  if ('const' in node) return `\`${JSON.stringify(node.const)}\``;
  if (Array.isArray(node.enum)) return node.enum.map((v) => `\`${JSON.stringify(v)}\``).join(' \\| ');
  if (Array.isArray(node.oneOf)) return node.oneOf.map((v) => typeText(asSchema(v), rootTitle)).join(' or ');
  if (node.type === 'array') {
    if (Array.isArray(node.prefixItems)) return `[${node.prefixItems.map((v) => typeText(asSchema(v), rootTitle)).join(', ')}]`;
    const items = asSchema(node.items);
    const inner = typeText(items, rootTitle);
    return `${inner.includes(' ') && !inner.startsWith('[') ? `(${inner})` : inner}[]`;
  }
  if (typeof node.type === 'string') return node.type;
  return 'any';
}

/** Limits worth telling a sender: ranges, lengths, item counts, defaults. */
export function constraintText(node: JsonSchema): string {
  const parts: string[] = [];
  const num = (k: string) => (typeof node[k] === 'number' ? (node[k] as number) : undefined);
  const min = num('minimum');
  const xmin = num('exclusiveMinimum');
  const max = num('maximum');
  if (min !== undefined && xmin === undefined) parts.push(`≥ ${min}`);
  if (xmin !== undefined) parts.push(`> ${xmin}`);
  if (max !== undefined && !(node.type === 'integer' && max === MAX_SAFE)) parts.push(`≤ ${max}`);
  if (num('exclusiveMaximum') !== undefined) parts.push(`< ${num('exclusiveMaximum')}`);
  const minLen = num('minLength');
  const maxLen = num('maxLength');
  if (minLen !== undefined || maxLen !== undefined) parts.push(`length ${minLen ?? 0}..${maxLen ?? '∞'}`);
  if (typeof node.pattern === 'string') parts.push(`pattern \`${node.pattern}\``);
  const isTuple = Array.isArray(node.prefixItems);
  const minItems = num('minItems');
  const maxItems = num('maxItems');
  if (!isTuple && (minItems !== undefined || maxItems !== undefined)) parts.push(`${minItems ?? 0}..${maxItems ?? '∞'} items`);
  if ('default' in node) parts.push(`default ${JSON.stringify(node.default)}`);
  return parts.join(', ');
}

function describe(node: JsonSchema, defs: JsonSchema): string {
  let text = typeof node.description === 'string' ? node.description : '';
  if (!text && typeof node.$ref === 'string') {
    const name = refName(node.$ref);
    const def = name ? asSchema(defs[name]) : {};
    if (typeof def.description === 'string') text = def.description;
  }
  if (!text && 'const' in node) text = 'always this value';
  const limits = constraintText(node);
  return [text, limits].filter((s) => s.length > 0).join('; ');
}

/** Rows for every field of an object schema, nested objects (and arrays of objects) flattened with dotted paths. */
export function fieldRows(schema: JsonSchema, defs: JsonSchema = asSchema(schema.$defs), prefix = '', rootTitle = ''): FieldRow[] {
  const rows: FieldRow[] = [];
  const properties = asSchema(schema.properties);
  const required = new Set(Array.isArray(schema.required) ? schema.required : []);
  for (const [name, value] of Object.entries(properties)) {
    const node = asSchema(value);
    const path = prefix ? `${prefix}.${name}` : name;
    rows.push({ path, type: typeText(node, rootTitle), required: required.has(name), description: describe(node, defs) });
    if (node.type === 'object' && node.properties) rows.push(...fieldRows(node, defs, path, rootTitle));
    const items = asSchema(node.items);
    if (node.type === 'array' && items.type === 'object' && items.properties) {
      rows[rows.length - 1].type = 'object[]';
      rows.push(...fieldRows(items, defs, `${path}[]`, rootTitle));
    }
  }
  return rows;
}

/** A Markdown table of the rows. Pipes inside cells are escaped. */
export function fieldTable(rows: FieldRow[]): string {
  const cell = (s: string) => s.replace(/\n/g, ' ').replace(/(?<!\\)\|/g, '\\|');
  const lines = ['| Field | Type | Required | Meaning, units, limits |', '| --- | --- | --- | --- |'];
  for (const row of rows) {
    lines.push(`| \`${row.path}\` | ${cell(row.type)} | ${row.required ? 'yes' : 'no'} | ${cell(row.description)} |`);
  }
  return lines.join('\n');
}
