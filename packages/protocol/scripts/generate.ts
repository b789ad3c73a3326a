import { mkdirSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { REPO_ROOT, SCHEMA_DIR, generateOutputs } from './outputs';

// `npm run generate -w @cam/protocol`: writes packages/protocol/schema/*.schema.json, index.json and
// docs/protocol.md from the zod schemas. Stale schema files (of removed schemas) are deleted.

function main(): void {
  const outputs = generateOutputs();
  const schemaDir = join(REPO_ROOT, SCHEMA_DIR);
  mkdirSync(schemaDir, { recursive: true });
  const keep = new Set([...outputs.keys()].filter((p) => p.startsWith(`${SCHEMA_DIR}/`)).map((p) => p.slice(SCHEMA_DIR.length + 1)));
  for (const file of readdirSync(schemaDir)) {
    if (file.endsWith('.json') && !keep.has(file)) rmSync(join(schemaDir, file));
  }
  for (const [path, content] of outputs) {
    const full = join(REPO_ROOT, path);
    mkdirSync(dirname(full), { recursive: true });
    writeFileSync(full, content);
  }
  console.log(`wrote ${outputs.size} files (${keep.size} in ${SCHEMA_DIR}, and the protocol doc)`);
}

main();
