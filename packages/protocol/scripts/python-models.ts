import { readFileSync, readdirSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { REPO_ROOT, SCHEMA_DIR } from './outputs';

// Writes packages/client-py/cam_sim/models.py, the Python SDK's typed models, from the JSON Schema files on
// disk (schema/index.json and every *.schema.json it lists), so whatever topics and methods exist get a
// type with no change here. Run after scripts/generate.ts (the package's `generate` script does both);
// `--check` compares instead of writing and exits 1 when the file is out of date (CI's drift check).
//
// Mapping: an object is a TypedDict (optional fields NotRequired; a key Python cannot spell in a class body
// makes it the functional form); a oneOf is a Union (object variants told apart by a const `kind` are named
// <Kind><Union>); an enum or const is a Literal; arrays are lists. A definition several files share is one
// type: where the input and output forms differ (a default makes a field required in the output), the
// fields are merged and a field is required only where every form requires it.

export const MODELS_PATH = 'packages/client-py/cam_sim/models.py';

type Json = null | boolean | number | string | Json[] | { [key: string]: Json };
type Schema = { [key: string]: Json };

type Ir =
  | { k: 'prim'; py: string }
  | { k: 'lit'; values: (string | number | boolean | null)[] }
  | { k: 'list'; item: Ir }
  | { k: 'dict'; value: Ir }
  | { k: 'ref'; name: string }
  | { k: 'union'; items: Ir[] };

interface Field {
  name: string;
  ir: Ir;
  required: boolean;
  description?: string;
}

type Named =
  | { k: 'object'; name: string; fields: Field[]; description?: string }
  | { k: 'alias'; name: string; ir: Ir; description?: string };

interface Index {
  protocolVersion: number;
  topics: Record<string, string>;
  methods: Record<string, { argument: string | null; result: string | null }>;
  schemas: { name: string; file: string; io: string; role: string }[];
}

const PY_KEYWORDS = new Set(
  'False None True and as assert async await break class continue def del elif else except finally for from global if import in is lambda nonlocal not or pass raise return try while with yield'.split(' '),
);

const isSchema = (v: Json | undefined): v is Schema => typeof v === 'object' && v !== null && !Array.isArray(v);

export const pascal = (text: string): string =>
  text
    .split(/[^A-Za-z0-9]+/)
    .filter((p) => p !== '')
    .map((p) => p[0].toUpperCase() + p.slice(1))
    .join('');

export const snake = (name: string): string =>
  name
    .replace(/([a-z0-9])([A-Z])/g, '$1_$2')
    .replace(/([A-Z]+)([A-Z][a-z])/g, '$1_$2')
    .replace(/[^A-Za-z0-9]+/g, '_')
    .toLowerCase();

class Registry {
  readonly named = new Map<string, Named>();

  add(item: Named): void {
    const seen = this.named.get(item.name);
    if (!seen) {
      this.named.set(item.name, item);
      return;
    }
    if (JSON.stringify(seen) === JSON.stringify(item)) return;
    if (seen.k === 'object' && item.k === 'object') {
      const fields = seen.fields.map((f) => {
        const other = item.fields.find((g) => g.name === f.name);
        if (!other) return { ...f, required: false };
        return { ...f, required: f.required && other.required, ir: mergeIr(f.ir, other.ir) };
      });
      for (const g of item.fields) if (!fields.some((f) => f.name === g.name)) fields.push({ ...g, required: false });
      this.named.set(item.name, { ...seen, fields });
      return;
    }
    const a = seen.k === 'alias' ? seen.ir : ({ k: 'ref', name: seen.name } as Ir);
    const b = item.k === 'alias' ? item.ir : ({ k: 'ref', name: item.name } as Ir);
    this.named.set(item.name, { k: 'alias', name: item.name, ir: mergeIr(a, b), description: seen.description });
  }
}

function mergeIr(a: Ir, b: Ir): Ir {
  if (JSON.stringify(a) === JSON.stringify(b)) return a;
  const items = [...(a.k === 'union' ? a.items : [a]), ...(b.k === 'union' ? b.items : [b])];
  const unique = items.filter((x, i) => items.findIndex((y) => JSON.stringify(y) === JSON.stringify(x)) === i);
  return unique.length === 1 ? unique[0] : { k: 'union', items: unique };
}

/** Converts one schema file; `title` names its root, `$ref: '#'` points back to it. */
class FileConverter {
  constructor(private readonly registry: Registry, private readonly root: Schema, private readonly title: string) {}

  run(): void {
    const defs = isSchema(this.root.$defs) ? this.root.$defs : {};
    for (const [name, def] of Object.entries(defs)) if (isSchema(def)) this.define(name, def);
    this.define(this.title, this.root);
  }

  private define(name: string, schema: Schema): void {
    const description = typeof schema.description === 'string' ? schema.description : undefined;
    if (this.isObject(schema)) {
      this.registry.add({ k: 'object', name, fields: this.fields(name, schema), description });
      return;
    }
    this.registry.add({ k: 'alias', name, ir: this.convert(schema, name), description });
  }

  private isObject(schema: Schema): boolean {
    return schema.type === 'object' && isSchema(schema.properties);
  }

  private fields(owner: string, schema: Schema): Field[] {
    const props = isSchema(schema.properties) ? schema.properties : {};
    const required = new Set(Array.isArray(schema.required) ? schema.required.map(String) : []);
    return Object.entries(props).map(([field, sub]) => {
      const s = isSchema(sub) ? sub : {};
      return {
        name: field,
        ir: this.convert(s, owner + pascal(field)),
        required: required.has(field),
        description: typeof s.description === 'string' ? s.description : undefined,
      };
    });
  }

  /** The type of a schema; `hint` names an inline object or union that needs a class of its own. */
  private convert(schema: Schema, hint: string): Ir {
    if (typeof schema.$ref === 'string') {
      const ref = schema.$ref;
      return { k: 'ref', name: ref === '#' ? this.title : ref.replace(/^#\/\$defs\//, '') };
    }
    if ('const' in schema) return { k: 'lit', values: [schema.const as string] };
    if (Array.isArray(schema.enum)) return { k: 'lit', values: schema.enum as string[] };
    if (Array.isArray(schema.oneOf) || Array.isArray(schema.anyOf)) {
      const options = ((schema.oneOf ?? schema.anyOf) as Json[]).filter(isSchema);
      return { k: 'union', items: options.map((o, i) => this.variant(o, hint, i)) };
    }
    const type = schema.type;
    if (Array.isArray(type)) return { k: 'union', items: type.map((t) => this.convert({ ...schema, type: t }, hint)) };
    switch (type) {
      case 'string':
        // Base64 text in JSON is bin over MessagePack (compact frames): either may arrive.
        if (schema.contentEncoding === 'base64') return { k: 'union', items: [{ k: 'prim', py: 'str' }, { k: 'prim', py: 'bytes' }] };
        return { k: 'prim', py: 'str' };
      case 'number':
        return { k: 'prim', py: 'float' };
      case 'integer':
        return { k: 'prim', py: 'int' };
      case 'boolean':
        return { k: 'prim', py: 'bool' };
      case 'null':
        return { k: 'prim', py: 'None' };
      case 'array': {
        if (isSchema(schema.items)) return { k: 'list', item: this.convert(schema.items, hint + 'Item') };
        const prefix = Array.isArray(schema.prefixItems) ? schema.prefixItems.filter(isSchema) : [];
        const items = prefix.map((p) => this.convert(p, hint + 'Item'));
        return { k: 'list', item: items.length === 0 ? { k: 'prim', py: 'Any' } : items.reduce(mergeIr) };
      }
      case 'object': {
        if (this.isObject(schema)) {
          this.define(hint, schema);
          return { k: 'ref', name: hint };
        }
        const extra = schema.additionalProperties;
        return { k: 'dict', value: isSchema(extra) ? this.convert(extra, hint + 'Value') : { k: 'prim', py: 'Any' } };
      }
      default:
        return { k: 'prim', py: 'Any' };
    }
  }

  private variant(option: Schema, union: string, i: number): Ir {
    if (!this.isObject(option)) return this.convert(option, `${union}${i + 1}`);
    const props = option.properties as Schema;
    const kind = isSchema(props.kind) && typeof props.kind.const === 'string' ? props.kind.const : null;
    const name = kind !== null ? pascal(kind) + union : `${union}${i + 1}`;
    this.define(name, option);
    return { k: 'ref', name };
  }
}

const pyLiteral = (v: string | number | boolean | null): string =>
  v === null ? 'None' : typeof v === 'boolean' ? (v ? 'True' : 'False') : JSON.stringify(v);

function deps(ir: Ir, out: Set<string>): Set<string> {
  if (ir.k === 'ref') out.add(ir.name);
  else if (ir.k === 'list') deps(ir.item, out);
  else if (ir.k === 'dict') deps(ir.value, out);
  else if (ir.k === 'union') for (const x of ir.items) deps(x, out);
  return out;
}

function render(ir: Ir, done: Set<string>): string {
  switch (ir.k) {
    case 'prim':
      return ir.py;
    case 'lit':
      return `Literal[${ir.values.map(pyLiteral).join(', ')}]`;
    case 'list':
      return `list[${render(ir.item, done)}]`;
    case 'dict':
      return `dict[str, ${render(ir.value, done)}]`;
    case 'ref':
      return done.has(ir.name) ? ir.name : JSON.stringify(ir.name); // a forward reference only in a cycle
    case 'union':
      return ir.items.length === 1 ? render(ir.items[0], done) : `Union[${ir.items.map((x) => render(x, done)).join(', ')}]`;
  }
}

// Every double quote is escaped, so neither a triple quote inside nor a quote at the end can close the literal.
const docstring = (text: string, indent = ''): string => `${indent}"""${text.replace(/\\/g, '\\\\').replace(/"/g, '\\"')}"""`;

const comment = (text: string, indent: string): string[] => {
  const words = text.split(/\s+/);
  const lines: string[] = [];
  let line = '';
  for (const w of words) {
    if (line && line.length + w.length + 1 > 100 - indent.length - 2) {
      lines.push(line);
      line = w;
    } else line = line ? `${line} ${w}` : w;
  }
  if (line) lines.push(line);
  return lines.map((l) => `${indent}#: ${l}`);
};

function renderNamed(item: Named, done: Set<string>): string[] {
  const out: string[] = [];
  if (item.k === 'alias') {
    if (item.description) out.push(...comment(item.description, ''));
    out.push(`${item.name} = ${render(item.ir, done)}`);
    return out;
  }
  const typed = (f: Field) => (f.required ? render(f.ir, done) : `NotRequired[${render(f.ir, done)}]`);
  const functional = item.fields.some((f) => PY_KEYWORDS.has(f.name) || !/^[A-Za-z_][A-Za-z0-9_]*$/.test(f.name));
  if (functional) {
    out.push(`${item.name} = TypedDict(${JSON.stringify(item.name)}, {`);
    for (const f of item.fields) {
      if (f.description) out.push(...comment(f.description, '    '));
      out.push(`    ${JSON.stringify(f.name)}: ${typed(f)},`);
    }
    out.push('})');
    if (item.description) out.push(`${item.name}.__doc__ = ${JSON.stringify(item.description)}`);
    return out;
  }
  out.push(`class ${item.name}(TypedDict):`);
  if (item.description) out.push(docstring(item.description, '    '));
  if (item.fields.length === 0 && !item.description) out.push('    pass');
  for (const f of item.fields) {
    if (f.description) out.push(...comment(f.description, '    '));
    out.push(`    ${f.name}: ${typed(f)}`);
  }
  return out;
}

/** Definitions in dependency order (post-order DFS, names sorted for stable output). */
function ordered(registry: Registry): Named[] {
  const result: Named[] = [];
  const state = new Map<string, 'visiting' | 'done'>();
  const visit = (name: string) => {
    const item = registry.named.get(name);
    if (!item || state.has(name)) return;
    state.set(name, 'visiting');
    const need = new Set<string>();
    if (item.k === 'alias') deps(item.ir, need);
    else for (const f of item.fields) deps(f.ir, need);
    for (const d of [...need].sort()) visit(d);
    state.set(name, 'done');
    result.push(item);
  };
  for (const name of [...registry.named.keys()].sort()) visit(name);
  return result;
}

const typeName = (file: string | null, byFile: Map<string, string>): string | null => (file === null ? null : (byFile.get(file) ?? null));

export function renderModels(schemaDir: string): string {
  const index = JSON.parse(readFileSync(join(schemaDir, 'index.json'), 'utf8')) as Index;
  const registry = new Registry();
  const byFile = new Map<string, string>();
  const files = [...new Set([...index.schemas.map((s) => s.file), ...readdirSync(schemaDir).filter((f) => f.endsWith('.schema.json')).sort()])];
  for (const file of files) {
    const doc = JSON.parse(readFileSync(join(schemaDir, file), 'utf8')) as Schema;
    const title = typeof doc.title === 'string' ? doc.title : file.replace(/\.schema\.json$/, '');
    byFile.set(file, title);
    new FileConverter(registry, doc, title).run();
  }
  const topics = Object.entries(index.topics).map(([name, file]) => [name, typeName(file, byFile) ?? 'Any'] as const);
  // Client methods the hub invokes on a client besides the topics (AdoptAgents, StatesRefused): named in index.json roles.
  const clientMethods = index.schemas
    .map((s) => [/^client method (\w+)/.exec(s.role)?.[1], s.name] as const)
    .filter((pair): pair is readonly [string, string] => pair[0] !== undefined && !(pair[0] in index.topics));
  const methods = Object.entries(index.methods).map(([name, m]) => ({ name, argument: typeName(m.argument, byFile), result: typeName(m.result, byFile) }));

  const done = new Set<string>();
  const lines: string[] = [
    '# Generated by packages/protocol/scripts/python-models.ts from packages/protocol/schema (`npm run generate -w',
    '# @cam/protocol`). Do not edit: change the zod schemas in packages/protocol and regenerate.',
    '"""Typed models of every CAM topic, hub method argument and result (TypedDicts: messages travel as plain dicts).',
    '',
    'Units: positions in metres and velocities in metres per second in the local ENU frame [east, north, up] around',
    'the world origin; attitude [roll, pitch, yaw] in radians; lat/lon in WGS84 degrees; hub times in milliseconds',
    'since the Unix epoch.',
    '"""',
    '',
    'from collections.abc import Awaitable, Callable',
    'from typing import Any, Literal, NotRequired, TypedDict, TypeVar, Union',
    '',
    `PROTOCOL_VERSION = ${index.protocolVersion}`,
    '',
  ];
  for (const item of ordered(registry)) {
    lines.push('', ...renderNamed(item, done), '');
    done.add(item.name);
  }
  const literal = (names: readonly string[]) => `Literal[\n${names.map((n) => `    ${JSON.stringify(n)},`).join('\n')}\n]`;
  lines.push(
    '',
    '#: The topics: each reaches a subscriber as the client method of the same name, with one argument.',
    `TopicName = ${literal(topics.map(([n]) => n))}`,
    `TOPICS: tuple[str, ...] = (${topics.map(([n]) => JSON.stringify(n)).join(', ')},)`,
    '#: The payload type of each topic.',
    `TOPIC_TYPES: dict[str, Any] = {${topics.map(([n, t]) => `${JSON.stringify(n)}: ${t}`).join(', ')}}`,
    '#: Client methods the hub invokes beside the topics, and their argument types.',
    `CLIENT_METHODS: dict[str, Any] = {${clientMethods.map(([n, t]) => `${JSON.stringify(n)}: ${t}`).join(', ')}}`,
    '',
    '#: The hub methods a client may invoke.',
    `MethodName = ${literal(methods.map((m) => m.name))}`,
    '#: Each hub method: (argument type, result type); None where it takes no argument or returns nothing.',
    `METHODS: dict[str, tuple[Any, Any]] = {\n${methods.map((m) => `    ${JSON.stringify(m.name)}: (${m.argument ?? 'None'}, ${m.result ?? 'None'}),`).join('\n')}\n}`,
    '',
    '_T = TypeVar("_T")',
    '#: A handler: a function or coroutine function of one message.',
    'Handler = Callable[[_T], Union[Awaitable[None], None]]',
    '',
    '',
    'class TopicHandlers:',
    '    """Typed registration: on_<topic>(handler) for every topic and client method; each returns a function that',
    '    removes the handler. The class mixing this in provides on(name, handler)."""',
    '',
    '    def on(self, topic: Any, handler: Handler[Any]) -> Callable[[], None]:',
    '        raise NotImplementedError',
  );
  for (const [name, type] of [...topics, ...clientMethods]) {
    lines.push('', `    def on_${snake(name)}(self, handler: Handler[${type}]) -> Callable[[], None]:`, `        return self.on(${JSON.stringify(name)}, handler)`);
  }
  lines.push(
    '',
    '',
    'class HubMethods:',
    '    """Every hub method as a typed coroutine (`client.hub.publish_no_fly_zone(zone)`); refusals raise the',
    '    invoker\'s HubError, naming the field."""',
    '',
    '    def __init__(self, invoke: Callable[..., Awaitable[Any]]) -> None:',
    '        self._invoke = invoke',
  );
  for (const m of methods) {
    const arg = m.argument ? `, argument: ${m.argument}` : '';
    const call = m.argument ? `${JSON.stringify(m.name)}, argument` : JSON.stringify(m.name);
    lines.push('', `    async def ${snake(m.name)}(self${arg}) -> ${m.result ?? 'None'}:`);
    lines.push(m.result ? `        return await self._invoke(${call})  # type: ignore[no-any-return]` : `        await self._invoke(${call})`);
  }
  return `${lines.join('\n').replace(/\n{3,}/g, '\n\n\n')}\n`;
}

/** The value of `--name VALUE`, if given. */
function option(name: string): string | undefined {
  const i = process.argv.indexOf(name);
  return i >= 0 ? process.argv[i + 1] : undefined;
}

function main(): void {
  const check = process.argv.includes('--check');
  // --schema-dir and --out: another export of the protocol, somewhere else (the SDK's tests use them).
  const text = renderModels(resolve(option('--schema-dir') ?? join(REPO_ROOT, SCHEMA_DIR)));
  const path = resolve(option('--out') ?? join(REPO_ROOT, MODELS_PATH));
  if (check) {
    let onDisk = '';
    try {
      onDisk = readFileSync(path, 'utf8');
    } catch {
      onDisk = '';
    }
    if (onDisk !== text) {
      console.error(`${MODELS_PATH} is out of date with ${SCHEMA_DIR}: run \`npm run generate -w @cam/protocol\` and commit the result`);
      process.exit(1);
    }
    console.log(`${MODELS_PATH} is up to date`);
    return;
  }
  writeFileSync(path, text);
  console.log(`wrote ${MODELS_PATH}`);
}

main();
