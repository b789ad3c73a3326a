import { readFile } from 'node:fs/promises';
import { type ConflictState, detectStates } from '@cam/sim';
import { CliError, defineCommand, number } from './command';

// `cam detect STATES.json --rpz M --hpz M --lookahead S`: state-based conflict detection over a file
// of states, for checks and research scripts. JSON in, JSON out.

function vec3(value: unknown, field: string): [number, number, number] {
  if (!Array.isArray(value) || value.length !== 3) throw new Error(`${field}: expected an array of 3 numbers [e, n, u]`);
  return value.map((c, k) => {
    if (typeof c !== 'number' || !Number.isFinite(c)) throw new Error(`${field}.${k}: expected a finite number, got ${JSON.stringify(c)}`);
    return c;
  }) as [number, number, number];
}

/** Validates the parsed file; errors name the field (`states.3.velocity.1`). */
export function parseStates(doc: unknown): ConflictState[] {
  if (typeof doc !== 'object' || doc === null || !('states' in doc)) throw new Error('states: expected an object { "states": [...] }');
  const list = (doc as { states: unknown }).states;
  if (!Array.isArray(list)) throw new Error('states: expected an array');
  const seen = new Set<string>();
  return list.map((s: unknown, i) => {
    const field = `states.${i}`;
    if (typeof s !== 'object' || s === null) throw new Error(`${field}: expected an object { id, position, velocity }`);
    const { id, position, velocity } = s as Record<string, unknown>;
    if (typeof id !== 'string' || id === '') throw new Error(`${field}.id: expected a non-empty string`);
    if (seen.has(id)) throw new Error(`${field}.id: duplicate id '${id}'`);
    seen.add(id);
    return { id, position: vec3(position, `${field}.position`), velocity: vec3(velocity, `${field}.velocity`) };
  });
}

const finiteOrNull = (x: number): number | null => (Number.isFinite(x) ? x : null);

async function readInput(file: string): Promise<string> {
  if (file !== '-') return readFile(file, 'utf8');
  const chunks: Buffer[] = [];
  for await (const chunk of process.stdin) chunks.push(chunk as Buffer);
  return Buffer.concat(chunks).toString('utf8');
}

const positive = { min: Number.MIN_VALUE, max: Number.MAX_VALUE };

export const detect = defineCommand({
  name: 'detect',
  summary: 'state-based conflict detection over a file of states; prints JSON',
  args: ['<STATES.json|->'],
  options: {
    rpz: { type: 'string', value: 'm', help: 'protected zone radius (horizontal), > 0' },
    hpz: { type: 'string', value: 'm', help: 'protected zone half-height, > 0' },
    lookahead: { type: 'string', value: 's', help: 'projection horizon, > 0' },
  },
  details: `State-based conflict detection (straight-line projection, closest point of approach) over the
states in STATES.json ('-' reads standard input):
  { "states": [{ "id": "a", "position": [e, n, u], "velocity": [e, n, u] }, ...] }
positions in local ENU metres, velocities in m/s. Prints
  { "conflicts": [{ "a", "b", "tcpa", "dcpa", "tin", "tout" }], "losses": [{ "a", "b", "distance" }] }
each unordered pair once with a < b (string order), sorted by a then b. Times in s from now,
distances horizontal in m. A conflict: closest approach closer than rpz horizontally while within
+-hpz vertically, entered before the lookahead and not yet exited. A loss: closer than rpz and
hpz now. tin / tout are null when unbounded (no relative motion and inside the zone).
`,
  async run(o, positionals) {
    const params = { rpz: number('rpz', o.rpz, positive), hpz: number('hpz', o.hpz, positive), lookahead: number('lookahead', o.lookahead, positive) };
    return detectFile(positionals[0], params);
  },
});

async function detectFile(file: string, params: { rpz: number; hpz: number; lookahead: number }): Promise<number> {
  let doc: unknown;
  try {
    doc = JSON.parse(await readInput(file));
  } catch (err) {
    throw new CliError(`${file}: ${(err as Error).message}`);
  }
  const result = detectStates(parseStates(doc), params);
  const out = {
    conflicts: result.conflicts.map((c) => ({ a: c.a, b: c.b, tcpa: c.tcpa, dcpa: c.dcpa, tin: finiteOrNull(c.tin), tout: finiteOrNull(c.tout) })),
    losses: result.losses,
  };
  process.stdout.write(`${JSON.stringify(out, null, 2)}\n`);
  return 0;
}
