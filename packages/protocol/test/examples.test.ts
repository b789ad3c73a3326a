import { describe, expect, it } from 'vitest';
import { Command, TOPICS, validate } from '../src/index';
import { schemaEntries } from '../scripts/catalog';
import { COMMAND_EXAMPLES, EXAMPLES } from '../scripts/examples';
import { generateSchemas } from '../scripts/outputs';
import { checkJsonSchema } from './json-schema-check';

// Every example the docs and schema files show is a valid message, survives JSON, and passes the JSON Schema.

describe('examples', () => {
  const entries = schemaEntries();

  it('every exported schema has at least one example', () => {
    for (const entry of entries) expect(EXAMPLES[entry.name]?.length ?? 0, entry.name).toBeGreaterThan(0);
    expect(Object.keys(EXAMPLES).sort()).toEqual(entries.map((e) => e.name).sort());
  });

  for (const entry of entries) {
    describe(entry.name, () => {
      const examples = EXAMPLES[entry.name] ?? [];

      it('validates with the zod schema', () => {
        for (const example of examples) {
          const result = validate(entry.name, entry.schema, example);
          expect(result.ok ? 'ok' : result.error).toBe('ok');
        }
      });

      it('round-trips through JSON unchanged', () => {
        for (const example of examples) {
          const text = JSON.stringify(example);
          const back: unknown = JSON.parse(text);
          expect(back).toEqual(example);
          expect(entry.schema.parse(back)).toEqual(entry.schema.parse(example));
          expect(JSON.stringify(entry.schema.parse(back))).toBe(JSON.stringify(entry.schema.parse(example)));
        }
      });
    });
  }

  it('passes the exported JSON Schema, and the schema file carries it', () => {
    for (const s of generateSchemas()) {
      const examples = s.document.examples;
      expect(Array.isArray(examples), s.entry.name).toBe(true);
      for (const example of examples as never[]) {
        expect(checkJsonSchema(s.document as never, example), s.entry.name).toEqual([]);
      }
    }
  });

  it('shows every command kind once', () => {
    const kinds = COMMAND_EXAMPLES.map((c) => c.command.kind);
    expect(kinds).toEqual(Command.options.map((o) => o.shape.kind.value));
    for (const c of COMMAND_EXAMPLES) expect(validate('AgentCommand', TOPICS.AgentCommand, c).ok).toBe(true);
  });

  it('output-mode files show defaults filled in (a zone in a snapshot always has floor and ceiling)', () => {
    const snapshot = generateSchemas().find((s) => s.entry.name === 'WorldSnapshot');
    const defs = snapshot?.document.$defs as Record<string, { required?: string[] }>;
    expect(defs.NoFlyZone.required).toEqual(expect.arrayContaining(['floor', 'ceiling']));
    const zone = generateSchemas().find((s) => s.entry.name === 'NoFlyZone');
    expect(zone?.document.required).not.toContain('floor');
  });
});
