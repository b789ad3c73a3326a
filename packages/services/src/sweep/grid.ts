
/** A --seeds or --set text that cannot be read; the message names the option and what is wrong. */
export class GridError extends Error {
  override name = 'GridError';
}

// The sweep's grid: seeds x every combination of the --set values, in a fixed order (parameters in the order
// given, values in the order given, seeds innermost), so that row n of runs.csv is always the same run.

export type ParamValue = number | string | boolean;
export interface ParamSet {
  path: string;
  values: ParamValue[];
}
export interface GridRun {
  index: number;
  seed: number;
  params: Record<string, ParamValue>;
}

const MAX_RUNS = 100_000;

/** `1..20`, `1,5,9`, `1..3,10..12`: each seed a whole number in [0, 2^32 - 1], none twice. */
export function parseSeeds(text: string): number[] {
  const out: number[] = [];
  for (const part of text.split(',')) {
    const range = /^\s*(\d+)\s*\.\.\s*(\d+)\s*$/.exec(part);
    const single = /^\s*(\d+)\s*$/.exec(part);
    if (range) {
      const [a, b] = [Number(range[1]), Number(range[2])];
      if (b < a) throw new GridError(`--seeds: '${part.trim()}' runs backwards (write ${b}..${a})`);
      if (b - a + 1 + out.length > MAX_RUNS) throw new GridError(`--seeds: more than ${MAX_RUNS} seeds`);
      for (let s = a; s <= b; s++) out.push(s);
    } else if (single) out.push(Number(single[1]));
    else throw new GridError(`--seeds: '${part.trim()}' is not a seed or a range (e.g. 1..20 or 1,2,5)`);
  }
  for (const s of out) if (s > 2 ** 32 - 1) throw new GridError(`--seeds: ${s} is out of range [0, 4294967295]`);
  const dup = out.find((s, i) => out.indexOf(s) !== i);
  if (dup !== undefined) throw new GridError(`--seeds: seed ${dup} is given twice`);
  return out;
}

/** `services.convoy.buffer=100,200,300`: a scenario field (dotted path, array items by index) and its values. */
export function parseSet(text: string): ParamSet {
  const eq = text.indexOf('=');
  if (eq <= 0) throw new GridError(`--set: '${text}' is not PATH=VALUE[,VALUE...] (e.g. services.convoy.buffer=100,200)`);
  const path = text.slice(0, eq).trim();
  if (!/^[A-Za-z_][\w-]*(\.[\w-]+)*$/.test(path)) throw new GridError(`--set: '${path}' is not a field path (e.g. services.convoy.buffer)`);
  if (path === 'seed') throw new GridError('--set: give seeds with --seeds, not --set seed=...');
  const raw = text.slice(eq + 1).split(',').map((v) => v.trim());
  if (raw.some((v) => v === '')) throw new GridError(`--set ${path}: an empty value in '${text.slice(eq + 1)}'`);
  const values = raw.map(parseValue);
  const dup = raw.find((v, i) => raw.indexOf(v) !== i);
  if (dup !== undefined) throw new GridError(`--set ${path}: value ${dup} is given twice`);
  return { path, values };
}

function parseValue(v: string): ParamValue {
  if (v === 'true') return true;
  if (v === 'false') return false;
  const n = Number(v);
  return Number.isFinite(n) && /^[-+]?(\d|\.\d)/.test(v) ? n : v;
}

export function makeGrid(seeds: number[], sets: ParamSet[]): GridRun[] {
  const paths = sets.map((s) => s.path);
  const dup = paths.find((p, i) => paths.indexOf(p) !== i);
  if (dup) throw new GridError(`--set ${dup} is given twice (list its values after one =, comma-separated)`);
  let combos: Record<string, ParamValue>[] = [{}];
  for (const s of sets) combos = combos.flatMap((c) => s.values.map((v) => ({ ...c, [s.path]: v })));
  if (combos.length * seeds.length > MAX_RUNS) throw new GridError(`the sweep has ${combos.length * seeds.length} runs, more than ${MAX_RUNS}`);
  const runs: GridRun[] = [];
  for (const params of combos) for (const seed of seeds) runs.push({ index: runs.length, seed, params });
  return runs;
}

/** A copy of the raw scenario document with the run's seed and parameter values set (objects made as needed). */
export function applyRun(raw: unknown, run: GridRun): Record<string, unknown> {
  const doc = structuredClone(raw) as Record<string, unknown>;
  doc.seed = run.seed;
  for (const [path, value] of Object.entries(run.params)) {
    const keys = path.split('.');
    let node: Record<string, unknown> = doc;
    for (const k of keys.slice(0, -1)) {
      const next = node[k];
      if (next === undefined || next === null) node[k] = {};
      else if (typeof next !== 'object') throw new GridError(`--set ${path}: '${k}' is a ${typeof next} in the scenario, not an object`);
      node = node[k] as Record<string, unknown>;
    }
    node[keys[keys.length - 1]] = value;
  }
  return doc;
}
