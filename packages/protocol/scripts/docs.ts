import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { FAR_RATE_HZ, HUB_METHODS, MAX_REGION_CELLS, PROTOCOL_VERSION, REGION_CELL_M, REGION_LAYER_M, TOPICS } from '../src/index';
import { METHOD_INFO, TOPIC_INFO } from './catalog';
import { ERROR_EXAMPLES } from './error-examples';
import { EXAMPLES } from './examples';
import { anchor, constraintText, fieldRows, fieldTable, typeText } from './fields';
import { isObject } from './json-schema';
import type { JsonSchema } from './json-schema';
import type { GeneratedSchema } from './outputs';

// Renders docs/protocol.md: the prose lives in protocol.template.md, the generated parts (field tables,
// examples, method table, error texts, client snippets) are filled in here from the exported schemas.

const HERE = dirname(fileURLToPath(import.meta.url));
const TEMPLATE = join(HERE, 'protocol.template.md');
const SNIPPETS = join(HERE, 'snippets');

const fence = (lang: string, body: string) => `\`\`\`${lang}\n${body.replace(/\n+$/, '')}\n\`\`\``;
const json = (value: unknown) => fence('json', readableJson(value));

/**
 * JSON for reading: two-space indent like JSON.stringify, but arrays of plain values and small flat objects
 * stay on one line, so a vector reads `[-412.5, 233.1, 120]` instead of five lines.
 */
export function readableJson(value: unknown, indent = ''): string {
  const flat = (v: unknown) => v === null || typeof v !== 'object';
  if (flat(value)) return JSON.stringify(value);
  const inner = `${indent}  `;
  if (Array.isArray(value)) {
    if (value.length === 0) return '[]';
    if (value.every(flat)) return `[${value.map((v) => JSON.stringify(v)).join(', ')}]`;
    return `[\n${value.map((v) => inner + readableJson(v, inner)).join(',\n')}\n${indent}]`;
  }
  const entries = Object.entries(value as Record<string, unknown>).filter(([, v]) => v !== undefined);
  if (entries.length === 0) return '{}';
  const oneLine = `{ ${entries.map(([k, v]) => `${JSON.stringify(k)}: ${JSON.stringify(v)}`).join(', ')} }`;
  if (entries.every(([, v]) => flat(v)) && oneLine.length <= 72) return oneLine;
  return `{\n${entries.map(([k, v]) => `${inner}${JSON.stringify(k)}: ${readableJson(v, inner)}`).join(',\n')}\n${indent}}`;
}

function bySchemaName(schemas: GeneratedSchema[]): Map<string, GeneratedSchema> {
  return new Map(schemas.map((s) => [s.entry.name, s]));
}

function schemaLink(name: string | null): string {
  if (name === null) return '(none)';
  return `[${name}](#${anchor(name)})`;
}

function methodTable(): string {
  for (const name of Object.keys(HUB_METHODS)) {
    if (!METHOD_INFO.some((m) => m.name === name)) {
      throw new Error(`hub method ${name} has no entry in packages/protocol/scripts/catalog.ts METHOD_INFO: give its argument, result and summary`);
    }
  }
  const lines = ['| Method | Argument | Result | What it does |', '| --- | --- | --- | --- |'];
  for (const m of METHOD_INFO) {
    lines.push(`| \`${m.name}\` | ${schemaLink(m.argument)} | ${m.result === null ? 'nothing' : schemaLink(m.result)} | ${m.summary} |`);
  }
  return lines.join('\n');
}

function firstExample(name: string): unknown {
  const list = EXAMPLES[name];
  if (!list || list.length === 0) throw new Error(`no example for ${name}: add one to scripts/examples.ts`);
  return list[0];
}

/** One section per argument/result schema that is not a topic (Hello, Subscription, Welcome, ...). */
function messageSections(schemas: GeneratedSchema[]): string {
  const topicNames = new Set<string>(TOPIC_INFO.map((t) => t.name));
  const parts: string[] = [];
  for (const s of schemas) {
    if (topicNames.has(s.entry.name)) continue;
    parts.push(`### ${s.entry.name}\n`);
    const description = typeof s.document.description === 'string' ? `${capitalize(s.document.description)}. ` : '';
    parts.push(`${description}Used as the ${s.entry.role}. Schema: [\`${s.file}\`](../packages/protocol/schema/${s.file}).\n`);
    parts.push(`${schemaBody(s.document, s.entry.name)}\n`);
    parts.push(`Example:\n\n${json(examplesOf(s)[0])}\n`);
  }
  return parts.join('\n').trimEnd();
}

function examplesOf(s: GeneratedSchema): unknown[] {
  return Array.isArray(s.document.examples) ? s.document.examples : [firstExample(s.entry.name)];
}

/** Field table for objects, type and limits for anything else. */
function schemaBody(doc: JsonSchema, title: string): string {
  if (doc.type === 'object') return fieldTable(fieldRows(doc, isObject(doc.$defs) ? doc.$defs : {}, '', title));
  const limits = constraintText(doc);
  return `Type: ${typeText(doc, title)}${limits ? ` (${limits})` : ''}.`;
}

function capitalize(s: string): string {
  return s.length > 0 ? s[0].toUpperCase() + s.slice(1) : s;
}

function topicSections(schemas: GeneratedSchema[]): string {
  const byName = bySchemaName(schemas);
  const parts: string[] = [];
  for (const name of Object.keys(TOPICS)) {
    if (!TOPIC_INFO.some((t) => t.name === name)) {
      throw new Error(`topic ${name} has no entry in packages/protocol/scripts/catalog.ts TOPIC_INFO: say who publishes and who receives it`);
    }
  }
  for (const topic of TOPIC_INFO) {
    const s = byName.get(topic.name);
    if (!s) throw new Error(`topic ${topic.name} has no generated schema`);
    const doc = s.document;
    parts.push(`### ${topic.name}\n`);
    if (typeof doc.description === 'string') parts.push(`${capitalize(doc.description)}.\n`);
    parts.push(`- **Published by:** ${topic.publishedBy}.`);
    parts.push(`- **Received by:** ${topic.receivedBy}, as the client method \`${topic.name}\` with one argument.`);
    for (const note of topic.notes) parts.push(`- ${note}`);
    parts.push(`- **Schema:** [\`${s.file}\`](../packages/protocol/schema/${s.file})\n`);
    parts.push(`${schemaBody(doc, topic.name)}\n`);
    const examples = examplesOf(s);
    parts.push(`Example:\n\n${json(examples[0])}\n`);
    if (examples.length > 1) {
      parts.push(`More examples, one a line:\n\n${fence('json', examples.slice(1).map((e) => JSON.stringify(e)).join('\n'))}\n`);
    }
  }
  return parts.join('\n').trimEnd();
}

/**
 * Shared types, taken from the sender-side (io 'input') documents, where every one of them appears;
 * definitions that only results use (WorldDescription in Welcome) are added from those.
 */
export function sharedDefinitions(schemas: GeneratedSchema[]): Map<string, JsonSchema> {
  const defs = new Map<string, JsonSchema>();
  const ordered = [...schemas.filter((s) => s.entry.io === 'input'), ...schemas.filter((s) => s.entry.io === 'output')];
  for (const s of ordered) {
    const own = isObject(s.document.$defs) ? s.document.$defs : {};
    for (const [name, def] of Object.entries(own)) {
      if (!isObject(def)) continue;
      const seen = defs.get(name);
      if (seen === undefined) defs.set(name, def);
      else if (s.entry.io === 'input' && JSON.stringify(seen) !== JSON.stringify(def)) {
        throw new Error(`shared type ${name} differs between schema files; give the two schemas different ids`);
      }
    }
  }
  return new Map([...defs.entries()].sort(([a], [b]) => (a < b ? -1 : 1)));
}

function sharedTypeSections(schemas: GeneratedSchema[]): string {
  const defs = sharedDefinitions(schemas);
  const allDefs: JsonSchema = Object.fromEntries(defs);
  // Topics and method messages have their own sections above; links to them land there.
  const documented = new Set(schemas.map((s) => s.entry.name));
  const parts: string[] = [];
  for (const [name, def] of defs) {
    if (documented.has(name)) continue;
    parts.push(`### ${name}\n`);
    if (typeof def.description === 'string') parts.push(`${capitalize(def.description)}.\n`);
    if (Array.isArray(def.oneOf)) {
      for (const variant of def.oneOf) {
        if (!isObject(variant)) continue;
        const props = isObject(variant.properties) ? variant.properties : {};
        const kind = isObject(props.kind) ? props.kind.const : undefined;
        const what = typeof variant.description === 'string' ? `: ${variant.description}` : '';
        parts.push(`**\`kind: ${JSON.stringify(kind)}\`**${what}\n`);
        parts.push(`${fieldTable(fieldRows(variant, allDefs, '', name))}\n`);
      }
    } else if (def.type === 'object') {
      parts.push(`${fieldTable(fieldRows(def, allDefs, '', name))}\n`);
    } else {
      const limits = constraintText(def);
      parts.push(`Type: ${typeText(def, name)}${limits ? `; ${limits}` : ''}.\n`);
    }
  }
  return parts.join('\n').trimEnd();
}

function errorExamples(): string {
  const lines = ['| Sent | Answer (the invocation\'s error) |', '| --- | --- |'];
  for (const e of ERROR_EXAMPLES) lines.push(`| ${e.what} | \`${e.error.replace(/\|/g, '\\|')}\` |`);
  return lines.join('\n');
}

function snippet(file: string): string {
  const lang = { py: 'python', java: 'java', cs: 'csharp', mjs: 'js', xml: 'xml' }[file.split('.').pop() ?? ''] ?? '';
  return fence(lang, readFileSync(join(SNIPPETS, file), 'utf8'));
}

function schemaFileTable(schemas: GeneratedSchema[]): string {
  const lines = ['| File | Role | Describes |', '| --- | --- | --- |'];
  for (const s of schemas) {
    const io = s.entry.io === 'input' ? 'what a sender may send (defaults optional)' : 'what the hub sends (defaults filled in)';
    lines.push(`| [\`${s.file}\`](../packages/protocol/schema/${s.file}) | ${s.entry.role} | ${io} |`);
  }
  return lines.join('\n');
}

/** The whole page. Throws on a placeholder the template uses but nothing fills, so a typo cannot ship. */
export function renderProtocolDoc(schemas: GeneratedSchema[]): string {
  const fills: Record<string, () => string> = {
    version: () => String(PROTOCOL_VERSION),
    methodTable,
    messageSections: () => messageSections(schemas),
    topicSections: () => topicSections(schemas),
    sharedTypes: () => sharedTypeSections(schemas),
    errorExamples,
    schemaFiles: () => schemaFileTable(schemas),
    regionCell: () => REGION_CELL_M.toLocaleString('en-US'),
    regionLayer: () => REGION_LAYER_M.toLocaleString('en-US'),
    regionMaxCells: () => MAX_REGION_CELLS.toLocaleString('en-US'),
    farRateHz: () => String(FAR_RATE_HZ),
  };
  const template = readFileSync(TEMPLATE, 'utf8');
  const page = template.replace(/\{\{([a-zA-Z]+)(?::([A-Za-z0-9_.-]+))?\}\}/g, (_m, key: string, arg?: string) => {
    if (key === 'snippet' && arg) return snippet(arg);
    const fill = fills[key];
    if (!fill) throw new Error(`protocol.template.md: unknown placeholder {{${key}}}`);
    return fill();
  });
  return `${page.replace(/\n+$/, '')}\n`;
}
