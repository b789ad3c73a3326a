import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { PROTOCOL_VERSION } from '../src/index';
import { METHOD_INFO, TOPIC_INFO, schemaEntries } from './catalog';
import type { SchemaEntry } from './catalog';
import { renderProtocolDoc } from './docs';
import { EXAMPLES } from './examples';
import { DIALECT, stringifyJson, toJsonSchemaDocument } from './json-schema';
import type { JsonSchema } from './json-schema';

// Everything the generator writes, as (path relative to the repository root, content) pairs.
// Pure and deterministic: no clock, no environment, the same bytes on every run.

/** The repository root, two levels above this package. */
export const REPO_ROOT = resolve(dirname(fileURLToPath(import.meta.url)), '../../..');

export const SCHEMA_DIR = 'packages/protocol/schema';
export const DOC_PATH = 'docs/protocol.md';

export interface GeneratedSchema {
  entry: SchemaEntry;
  file: string;
  document: JsonSchema;
}

export function schemaFileName(name: string): string {
  return `${name}.schema.json`;
}

export function generateSchemas(): GeneratedSchema[] {
  return schemaEntries().map((entry) => ({
    entry,
    file: schemaFileName(entry.name),
    document: toJsonSchemaDocument(entry, EXAMPLES[entry.name] ?? []),
  }));
}

/** index.json: the protocol version and where the schema of every topic, argument and result lives. */
export function schemaIndex(schemas: GeneratedSchema[]): unknown {
  const file = (name: string | null) => (name === null ? null : schemaFileName(name));
  return {
    protocolVersion: PROTOCOL_VERSION,
    dialect: DIALECT,
    topics: Object.fromEntries(TOPIC_INFO.map((t) => [t.name, file(t.name)])),
    methods: Object.fromEntries(METHOD_INFO.map((m) => [m.name, { argument: file(m.argument), result: file(m.result) }])),
    schemas: schemas.map((s) => ({ name: s.entry.name, file: s.file, io: s.entry.io, role: s.entry.role })),
  };
}

/** Map of repository-relative path to file content, in a stable order. */
export function generateOutputs(): Map<string, string> {
  const schemas = generateSchemas();
  const out = new Map<string, string>();
  for (const s of schemas) out.set(`${SCHEMA_DIR}/${s.file}`, stringifyJson(s.document));
  out.set(`${SCHEMA_DIR}/index.json`, stringifyJson(schemaIndex(schemas)));
  out.set(DOC_PATH, renderProtocolDoc(schemas));
  return out;
}
