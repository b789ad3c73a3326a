#!/usr/bin/env node
// The dependency check of `npm test`: the rules of .dependency-cruiser.cjs (which way packages and the
// hub's folders depend) plus no cycle between the parts (see part() below). dependency-cruiser's folder
// scope adds a folder's subfolders into it, so a file at the top of apps/hub/src importing
// apps/hub/src/cam while cam imports that file goes unseen; here the top files are a part of their
// own, so such a pair is a cycle. Violations listed in .dependency-cruiser-known-violations.json are
// old ones inside one part, reported but not failing; a new one fails.
//
//   node scripts/check-deps.mjs              check the repository (exit 1 on a violation)
//   node scripts/check-deps.mjs --self-test  first prove on scripts/deps-fixture that a wrong-way
//                                            import and a folder cycle are caught, then check
//   node scripts/check-deps.mjs --graph      also print the graph between the parts (CONTRIBUTING.md)
import { existsSync, readFileSync } from 'node:fs';
import { join, relative } from 'node:path';
import { fileURLToPath } from 'node:url';
import { cruise } from 'dependency-cruiser';
import extractDepcruiseOptions from 'dependency-cruiser/config-utl/extract-depcruise-options';
import extractTSConfig from 'dependency-cruiser/config-utl/extract-ts-config';

const ROOT = fileURLToPath(new URL('..', import.meta.url));
const FIXTURE = join(ROOT, 'scripts/deps-fixture');
const SCANNED = ['apps', 'packages', 'e2e', 'bench', 'examples'];
const KNOWN = join(ROOT, '.dependency-cruiser-known-violations.json');

/**
 * The parts: each package, each app, e2e, bench, examples; inside the hub each folder of src (and
 * cam/handover), the files at the top of src, and its tests. The graph between them has no cycle.
 */
function part(path) {
  const hub = /^apps\/hub\/(src\/cam\/handover|src\/[^/]+(?=\/)|src|test)\//.exec(path);
  if (hub) return `apps/hub/${hub[1]}`;
  const workspace = /^(packages|apps)\/[^/]+(?=\/)/.exec(path);
  if (workspace) return workspace[0];
  return path.includes('/') ? path.slice(0, path.indexOf('/')) : '.';
}

/** The order parts are printed in: bottom first. */
const ORDER = ['packages/testing', 'packages/protocol', 'packages/client', 'packages/sim', 'packages/services', 'apps/hub/src/signalr', 'apps/hub/src/metrics', 'apps/hub/src/cam', 'apps/hub/src/cam/handover', 'apps/hub/src/diag', 'apps/hub/src/children', 'apps/hub/src', 'apps/hub/test', 'apps/web', 'e2e', 'bench', 'examples'];
const rank = (p) => (ORDER.includes(p) ? ORDER.indexOf(p) : ORDER.length);

async function cruiseTree(baseDir, paths, knownViolations) {
  const options = await extractDepcruiseOptions(join(ROOT, '.dependency-cruiser.cjs'));
  if (knownViolations) options.knownViolations = knownViolations;
  options.tsConfig = { fileName: join(ROOT, 'tsconfig.json') };
  const tsConfig = extractTSConfig(join(ROOT, 'tsconfig.json'));
  const cwd = process.cwd();
  // dependency-cruiser takes paths, and matches the rules' paths, relative to the working folder.
  process.chdir(baseDir);
  try {
    const { output } = await cruise(paths, { ...options, baseDir, validate: true }, {}, { tsConfig });
    return output;
  } finally {
    process.chdir(cwd);
  }
}

/** Edges between groups of modules (no self edges); only modules of the cruised tree count. */
function groupEdges(modules, groupOf) {
  const edges = new Map();
  for (const module of modules) {
    if (module.coreModule || module.couldNotResolve || module.source.includes('node_modules/')) continue;
    const from = groupOf(module.source);
    if (from === undefined) continue;
    if (!edges.has(from)) edges.set(from, new Map());
    for (const dependency of module.dependencies) {
      if (dependency.coreModule || dependency.couldNotResolve || dependency.resolved.includes('node_modules/')) continue;
      const to = groupOf(dependency.resolved);
      if (to === undefined || to === from) continue;
      const targets = edges.get(from);
      if (!targets.has(to)) targets.set(to, []);
      targets.get(to).push(`${module.source} -> ${dependency.resolved}`);
    }
  }
  return edges;
}

/** Strongly connected components with more than one group (Tarjan): each is a cycle. */
function cycles(edges) {
  let index = 0;
  const indexOf = new Map();
  const low = new Map();
  const stack = [];
  const onStack = new Set();
  const found = [];
  const visit = (v) => {
    indexOf.set(v, index);
    low.set(v, index);
    index++;
    stack.push(v);
    onStack.add(v);
    for (const w of edges.get(v)?.keys() ?? []) {
      if (!indexOf.has(w)) {
        visit(w);
        low.set(v, Math.min(low.get(v), low.get(w)));
      } else if (onStack.has(w)) low.set(v, Math.min(low.get(v), indexOf.get(w)));
    }
    if (low.get(v) === indexOf.get(v)) {
      const component = [];
      let w;
      do {
        w = stack.pop();
        onStack.delete(w);
        component.push(w);
      } while (w !== v);
      if (component.length > 1) found.push(component.sort());
    }
  };
  for (const v of edges.keys()) if (!indexOf.has(v)) visit(v);
  return found;
}


/** The problems of a tree: rule violations and folder cycles, as lines of text. */
export async function problems(baseDir, paths, knownViolations) {
  const result = await cruiseTree(baseDir, paths, knownViolations);
  const lines = [];
  const known = [];
  for (const v of result.summary.violations) {
    if (v.rule.severity !== 'error') {
      known.push(`${v.rule.name}: ${v.cycle ? [v.from, ...v.cycle.map((c) => c.name ?? c)].join(' -> ') : `${v.from} -> ${v.to}`}`);
      continue;
    }
    const where = v.cycle ? [v.from, ...v.cycle.map((c) => c.name ?? c)].join(' -> ') : `${v.from} -> ${v.to}`;
    lines.push(`${v.rule.name}: ${where}`);
  }
  const folders = groupEdges(result.modules, part);
  for (const component of cycles(folders)) {
    const evidence = component.flatMap((from) =>
      component.filter((to) => folders.get(from)?.has(to)).map((to) => `    ${folders.get(from).get(to)[0]}`),
    );
    lines.push(`part-cycle: ${component.join(' <-> ')}\n${evidence.join('\n')}`);
  }
  return { lines, known, result };
}

function printGraph(modules) {
  const edges = groupEdges(modules, part);
  const names = [...edges.keys()].sort((a, b) => rank(a) - rank(b) || a.localeCompare(b));
  const label = (p) => (p === 'apps/hub/src' ? 'apps/hub/src (top files)' : p);
  console.log('import graph between the parts (a -> b: a imports b; the count of imports):');
  for (const from of names) {
    const targets = [...(edges.get(from)?.entries() ?? [])].sort(([a], [b]) => rank(a) - rank(b) || a.localeCompare(b));
    console.log(`  ${label(from)} -> ${targets.map(([to, via]) => `${label(to)} (${via.length})`).join(', ') || '(nothing)'}`);
  }
  const loops = cycles(edges);
  console.log(loops.length === 0 ? 'cycles between the parts: none' : `cycles between the parts: ${loops.map((c) => c.map(label).join(' <-> ')).join('; ')}`);
}

/** The fixture holds one known mistake per kind; each must be reported. */
const EXPECTED_IN_FIXTURE = [
  /^workspace-by-package-name: packages\/protocol\/src\/index\.ts -> packages\/client\/src\/index\.ts$/,
  /^protocol-stands-alone: packages\/protocol\/src\/index\.ts -> packages\/client\/src\/index\.ts$/,
  /^packages-below-apps: packages\/services\/test\/live\.test\.ts -> apps\/hub\/src\/server\.ts$/,
  /^hub-top-files-on-top: apps\/hub\/src\/cam\/hub\.ts -> apps\/hub\/src\/metrics\.ts$/,
  /^part-cycle: apps\/hub\/src <-> apps\/hub\/src\/cam\n/,
];

async function selfTest() {
  const { lines } = await problems(FIXTURE, ['apps', 'packages']);
  const missing = EXPECTED_IN_FIXTURE.filter((pattern) => !lines.some((line) => pattern.test(line)));
  if (missing.length > 0) {
    console.error(`dependency check self-test: the known-bad fixture ${relative(ROOT, FIXTURE)} was not caught:`);
    for (const pattern of missing) console.error(`  expected a problem matching ${pattern}`);
    console.error(`reported:\n${lines.map((l) => `  ${l}`).join('\n') || '  (nothing)'}`);
    return false;
  }
  console.log(`dependency check self-test: the known-bad fixture gives the ${EXPECTED_IN_FIXTURE.length} expected problems`);
  return true;
}

async function main(argv) {
  const started = performance.now();
  if (argv.includes('--self-test') && !(await selfTest())) return 1;
  const knownViolations = existsSync(KNOWN) ? JSON.parse(readFileSync(KNOWN, 'utf8')) : undefined;
  const { lines, known, result } = await problems(ROOT, SCANNED, knownViolations);
  for (const line of known) console.log(`dependency check: known, to be removed by its owner: ${line}`);
  if (argv.includes('--graph')) printGraph(result.modules);
  const ms = Math.round(performance.now() - started);
  if (lines.length > 0) {
    console.error(`dependency check: ${lines.length} problem(s) (rules in .dependency-cruiser.cjs, see CONTRIBUTING.md):`);
    for (const line of lines) console.error(`  ${line}`);
    return 1;
  }
  console.log(`dependency check: ${result.summary.totalCruised} modules, ${result.summary.totalDependenciesCruised} imports, no wrong-way import, no cycle (${ms} ms)`);
  return 0;
}

if (process.argv[1] === fileURLToPath(import.meta.url)) process.exitCode = await main(process.argv.slice(2));
