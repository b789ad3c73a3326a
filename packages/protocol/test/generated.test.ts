import { existsSync, readFileSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { HUB_METHODS, PROTOCOL_VERSION, TOPICS } from '../src/index';
import { METHOD_INFO, TOPIC_INFO } from '../scripts/catalog';
import { REPO_ROOT, SCHEMA_DIR, generateOutputs } from '../scripts/outputs';

// The files on disk are generated; these tests keep them in step with the zod schemas.

const REGENERATE = 'out of date: run `npm run generate -w @cam/protocol` and commit the result';

describe('generated files', () => {
  const outputs = generateOutputs();

  it('writes one schema file per topic and per method argument and result, plus index.json and the doc', () => {
    const paths = [...outputs.keys()];
    for (const topic of Object.keys(TOPICS)) expect(paths).toContain(`${SCHEMA_DIR}/${topic}.schema.json`);
    for (const name of ['Hello', 'Subscription', 'Welcome', 'WorldSnapshot', 'AnnounceResult', 'HubTime', 'AdoptAgents', 'StatesRefused']) {
      expect(paths).toContain(`${SCHEMA_DIR}/${name}.schema.json`);
    }
    expect(paths).toContain(`${SCHEMA_DIR}/index.json`);
    expect(paths).toContain('docs/protocol.md');
  });

  for (const [path, content] of outputs) {
    it(`${path} on disk equals the generator's output`, () => {
      const full = join(REPO_ROOT, path);
      expect(existsSync(full), `${path} is missing: ${REGENERATE}`).toBe(true);
      const onDisk = readFileSync(full, 'utf8');
      expect(onDisk === content, `${path} is ${REGENERATE}`).toBe(true);
    });
  }

  it('leaves no stale schema files behind', () => {
    const expected = new Set([...outputs.keys()].filter((p) => p.startsWith(SCHEMA_DIR)).map((p) => p.slice(SCHEMA_DIR.length + 1)));
    const stale = readdirSync(join(REPO_ROOT, SCHEMA_DIR)).filter((f) => !expected.has(f));
    expect(stale, `stale files in ${SCHEMA_DIR}: ${REGENERATE}`).toEqual([]);
  });

  it('is deterministic: a second run gives the same bytes', () => {
    const again = generateOutputs();
    expect([...again.keys()]).toEqual([...outputs.keys()]);
    for (const [path, content] of again) expect(content === outputs.get(path), path).toBe(true);
  });

  it('index.json names the protocol version and a file for every topic and method', () => {
    const index = JSON.parse(outputs.get(`${SCHEMA_DIR}/index.json`) ?? '{}');
    expect(index.protocolVersion).toBe(PROTOCOL_VERSION);
    expect(Object.keys(index.topics).sort()).toEqual(Object.keys(TOPICS).sort());
    for (const [name, spec] of Object.entries(HUB_METHODS)) {
      if (spec.argument) expect(index.methods[name]?.argument, name).toMatch(/\.schema\.json$/);
      else expect(index.methods[name]?.argument, name).toBeNull();
    }
    for (const file of [...Object.values(index.topics), ...Object.values(index.methods).flatMap((m) => Object.values(m as object))]) {
      if (file !== null) expect(outputs.has(`${SCHEMA_DIR}/${file}`), String(file)).toBe(true);
    }
  });

  it('every schema file is draft 2020-12 with a title and no dangling $ref', () => {
    for (const [path, content] of outputs) {
      if (!path.endsWith('.schema.json')) continue;
      const doc = JSON.parse(content);
      expect(doc.$schema, path).toBe('https://json-schema.org/draft/2020-12/schema');
      expect(path.endsWith(`/${doc.title}.schema.json`), path).toBe(true);
      for (const ref of content.matchAll(/"\$ref": "([^"]+)"/g)) {
        const target = ref[1];
        if (target === '#') continue;
        expect(target.startsWith('#/$defs/') && doc.$defs?.[target.slice(8)] !== undefined, `${path}: ${target}`).toBe(true);
      }
    }
  });

  it('the catalog covers every topic and hub method of the protocol, and nothing else', () => {
    const hint = 'packages/protocol/scripts/catalog.ts (TOPIC_INFO, METHOD_INFO) must list every topic and hub method';
    expect(TOPIC_INFO.map((t) => t.name).sort(), hint).toEqual(Object.keys(TOPICS).sort());
    expect(METHOD_INFO.map((m) => m.name), hint).toEqual(Object.keys(HUB_METHODS));
    for (const m of METHOD_INFO) {
      const spec = HUB_METHODS[m.name];
      expect([m.argument, m.result], m.name).toEqual([spec.argument?.name ?? null, spec.result?.name ?? null]);
    }
  });
});

describe('docs/protocol.md', () => {
  const doc = generateOutputs().get('docs/protocol.md') ?? '';

  it('documents every topic, hub method and the connection essentials', () => {
    for (const topic of Object.keys(TOPICS)) expect(doc).toContain(`### ${topic}\n`);
    for (const m of METHOD_INFO) expect(doc).toContain(`| \`${m.name}\` |`);
    for (const text of ['/hub', 'negotiate', 'MessagePack', 'protocolVersion', '<Topic>: <field path>: <problem>', 'ENU']) {
      expect(doc).toContain(text);
    }
    expect(doc).toContain(`version ${PROTOCOL_VERSION}`);
  });

  it('has a snippet for Python, Java, C# and JavaScript, each with the current protocol version', () => {
    for (const lang of ['python', 'java', 'csharp', 'js']) expect(doc).toContain(`\`\`\`${lang}\n`);
    const snippets = join(REPO_ROOT, 'packages/protocol/scripts/snippets');
    const versions: Record<string, RegExp> = {
      'cam_demo.py': /PROTOCOL_VERSION = (\d+)/,
      'CamDemo.java': /PROTOCOL_VERSION = (\d+);/,
      'Program.cs': /const int ProtocolVersion = (\d+);/,
      'demo.mjs': /const PROTOCOL_VERSION = (\d+);/,
    };
    for (const [file, pattern] of Object.entries(versions)) {
      const match = readFileSync(join(snippets, file), 'utf8').match(pattern);
      expect(match?.[1], `${file} states the protocol version`).toBe(String(PROTOCOL_VERSION));
    }
  });

  it('has only working internal links', () => {
    const anchors = new Set([...doc.matchAll(/^#{2,3} (.+)$/gm)].map((m) => m[1].toLowerCase().replace(/[^a-z0-9 -]/g, '').replace(/ /g, '-')));
    for (const link of doc.matchAll(/\]\(#([^)]+)\)/g)) expect(anchors.has(link[1]), `#${link[1]}`).toBe(true);
  });

  it('links only to files and folders that exist', () => {
    const links = [...doc.matchAll(/\]\((\.\.\/[^)#]+)\)/g)].map((m) => m[1]);
    expect(links.length).toBeGreaterThan(10);
    for (const link of links) expect(existsSync(join(REPO_ROOT, 'docs', link)), link).toBe(true);
  });
});
