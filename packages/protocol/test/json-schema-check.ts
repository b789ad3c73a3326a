// A small JSON Schema (draft 2020-12) checker for the keywords the exported files use, so tests can show that
// the files accept and refuse the same messages as the zod schemas. It throws on any keyword it does not know,
// so a new keyword in the export cannot make a check pass by being ignored.

type Json = null | boolean | number | string | Json[] | { [key: string]: Json };
type Schema = { [key: string]: Json } | boolean;

const ANNOTATIONS = new Set(['$schema', '$id', 'title', 'description', 'default', 'examples', '$defs']);
const KNOWN = new Set([
  ...ANNOTATIONS, '$ref', 'type', 'const', 'enum', 'properties', 'required', 'additionalProperties', 'prefixItems',
  'items', 'minItems', 'maxItems', 'minLength', 'maxLength', 'pattern', 'minimum', 'exclusiveMinimum', 'maximum',
  'exclusiveMaximum', 'oneOf', 'anyOf', 'allOf', 'contentEncoding',
]);

function isObj(v: unknown): v is { [key: string]: Json } {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

function typeOk(type: string, v: Json): boolean {
  switch (type) {
    case 'object': return isObj(v);
    case 'array': return Array.isArray(v);
    case 'string': return typeof v === 'string';
    case 'boolean': return typeof v === 'boolean';
    case 'number': return typeof v === 'number' && Number.isFinite(v);
    case 'integer': return typeof v === 'number' && Number.isInteger(v);
    case 'null': return v === null;
    default: throw new Error(`unknown type ${type}`);
  }
}

function deepEqual(a: Json, b: Json): boolean {
  return JSON.stringify(a) === JSON.stringify(b);
}

/** Returns the JSON paths of the problems found; empty means valid. */
export function checkJsonSchema(root: Schema, value: Json): string[] {
  const errors: string[] = [];
  const resolve = (ref: string): Schema => {
    if (ref === '#') return root;
    const prefix = '#/$defs/';
    if (!ref.startsWith(prefix) || !isObj(root) || !isObj(root.$defs)) throw new Error(`unsupported $ref ${ref}`);
    const target = root.$defs[ref.slice(prefix.length)];
    if (target === undefined || !(isObj(target) || typeof target === 'boolean')) throw new Error(`dangling $ref ${ref}`);
    return target;
  };
  const visit = (schema: Schema, v: Json, path: string, out: string[]): void => {
    if (schema === true) return;
    if (schema === false) { out.push(`${path}: not allowed`); return; }
    for (const key of Object.keys(schema)) if (!KNOWN.has(key)) throw new Error(`unsupported keyword ${key} at ${path}`);
    if (typeof schema.$ref === 'string') visit(resolve(schema.$ref), v, path, out);
    if (typeof schema.type === 'string' && !typeOk(schema.type, v)) { out.push(`${path}: not ${schema.type}`); return; }
    if ('const' in schema && !deepEqual(schema.const, v)) out.push(`${path}: not ${JSON.stringify(schema.const)}`);
    if (Array.isArray(schema.enum) && !schema.enum.some((e) => deepEqual(e, v))) out.push(`${path}: not in enum`);
    if (typeof v === 'number') {
      if (typeof schema.minimum === 'number' && v < schema.minimum) out.push(`${path}: below minimum`);
      if (typeof schema.maximum === 'number' && v > schema.maximum) out.push(`${path}: above maximum`);
      if (typeof schema.exclusiveMinimum === 'number' && v <= schema.exclusiveMinimum) out.push(`${path}: not above exclusiveMinimum`);
      if (typeof schema.exclusiveMaximum === 'number' && v >= schema.exclusiveMaximum) out.push(`${path}: not below exclusiveMaximum`);
    }
    if (typeof v === 'string') {
      const length = [...v].length;
      if (typeof schema.minLength === 'number' && length < schema.minLength) out.push(`${path}: too short`);
      if (typeof schema.maxLength === 'number' && length > schema.maxLength) out.push(`${path}: too long`);
      if (typeof schema.pattern === 'string' && !new RegExp(schema.pattern, 'u').test(v)) out.push(`${path}: pattern`);
    }
    if (Array.isArray(v)) {
      if (typeof schema.minItems === 'number' && v.length < schema.minItems) out.push(`${path}: too few items`);
      if (typeof schema.maxItems === 'number' && v.length > schema.maxItems) out.push(`${path}: too many items`);
      const prefix = Array.isArray(schema.prefixItems) ? schema.prefixItems : [];
      prefix.forEach((s, i) => { if (i < v.length) visit(s as Schema, v[i], `${path}/${i}`, out); });
      if (schema.items !== undefined) {
        for (let i = prefix.length; i < v.length; i++) visit(schema.items as Schema, v[i], `${path}/${i}`, out);
      }
    }
    if (isObj(v)) {
      const props = isObj(schema.properties) ? schema.properties : {};
      if (Array.isArray(schema.required)) {
        for (const name of schema.required) if (typeof name === 'string' && !(name in v)) out.push(`${path}/${name}: required`);
      }
      for (const [name, child] of Object.entries(v)) {
        if (name in props) visit(props[name] as Schema, child, `${path}/${name}`, out);
        else if (schema.additionalProperties !== undefined) visit(schema.additionalProperties as Schema, child, `${path}/${name}`, out);
      }
    }
    const branches = (key: 'oneOf' | 'anyOf' | 'allOf') => (Array.isArray(schema[key]) ? (schema[key] as Schema[]) : null);
    const passing = (list: Schema[]) => list.filter((s) => { const sub: string[] = []; visit(s, v, path, sub); return sub.length === 0; }).length;
    const oneOf = branches('oneOf');
    if (oneOf && passing(oneOf) !== 1) out.push(`${path}: matches ${passing(oneOf)} of oneOf`);
    const anyOf = branches('anyOf');
    if (anyOf && passing(anyOf) === 0) out.push(`${path}: matches none of anyOf`);
    const allOf = branches('allOf');
    if (allOf) for (const s of allOf) visit(s, v, path, out);
  };
  visit(root, value, '', errors);
  return errors;
}
