import { readFile } from 'node:fs/promises';
import { basename } from 'node:path';
import { isNode, LineCounter, parseDocument } from 'yaml';
import { convoyGraphProblem } from '@cam/sim';
import { Scenario } from './schema';
import { applyVariation } from './variation';

// Reads a scenario (JSON is YAML too, so one parser serves both and gives line numbers for either) and checks it
// against the schema, plus the cross references the schema cannot see (agent ids used by convoys and events).

export class ScenarioError extends Error {
  constructor(message: string, readonly issues: string[]) {
    super(message);
    this.name = 'ScenarioError';
  }
}

type PathKey = string | number;

/** Parses scenario text. Errors name the file, line and column, and the field path. */
export function parseScenario(text: string, file = 'scenario'): Scenario {
  const lines = new LineCounter();
  const doc = parseDocument(text, { lineCounter: lines, prettyErrors: false });
  const where = (offset: number | undefined): string => {
    if (offset === undefined) return file;
    const { line, col } = lines.linePos(offset);
    return `${file}:${line}:${col}`;
  };
  if (doc.errors.length > 0) {
    const issues = doc.errors.slice(0, 5).map((e) => `${where(e.pos[0])}: ${e.message.split('\n')[0]}`);
    throw new ScenarioError(`scenario ${file} is not valid YAML/JSON:\n  ${issues.join('\n  ')}`, issues);
  }
  const locate = (path: PathKey[]): string => {
    // The deepest node on the path that exists: a missing field is reported at its parent object.
    for (let n = path.length; n >= 0; n--) {
      const node = n === 0 ? doc.contents : doc.getIn(path.slice(0, n), true);
      if (isNode(node) && node.range) return where(node.range[0]);
    }
    return file;
  };
  const raw: unknown = doc.toJS();
  const result = Scenario.safeParse(raw);
  if (!result.success) {
    const issues = result.error.issues.slice(0, 10).map((issue) => {
      const path = issue.path.filter((k): k is PathKey => typeof k === 'string' || typeof k === 'number');
      return `${locate(path)}: ${path.length ? path.join('.') : '(top level)'}: ${issue.message}`;
    });
    throw new ScenarioError(`scenario ${file} is invalid:\n  ${issues.join('\n  ')}`, issues);
  }
  const scenario = result.data;
  const issues = crossCheck(scenario).map(({ path, message }) => `${locate(path)}: ${path.join('.')}: ${message}`);
  if (issues.length > 0) throw new ScenarioError(`scenario ${file} is invalid:\n  ${issues.join('\n  ')}`, issues);
  return applyVariation(scenario);
}

/** References between parts of the scenario: every id used must be declared once. */
function crossCheck(s: Scenario): { path: PathKey[]; message: string }[] {
  const out: { path: PathKey[]; message: string }[] = [];
  const ids = new Set<string>();
  s.agents.forEach((a, i) => {
    if (ids.has(a.id)) out.push({ path: ['agents', i, 'id'], message: `duplicate agent id '${a.id}'` });
    ids.add(a.id);
  });
  if (s.traffic) {
    const clash = s.agents.findIndex((a) => /^traffic-\d+$/.test(a.id) && Number(a.id.slice(8)) <= s.traffic!.count);
    if (clash >= 0) out.push({ path: ['agents', clash, 'id'], message: `'${s.agents[clash].id}' is also the id of a traffic agent` });
  }
  const inConvoy = new Map<string, string>();
  s.convoys.forEach((c, i) => {
    if (!c.members.includes(c.leader)) out.push({ path: ['convoys', i, 'leader'], message: `leader '${c.leader}' is not among the members` });
    const graphProblem = convoyGraphProblem(c.params?.graph, c.members, c.leader, 'graph');
    if (graphProblem) out.push({ path: ['convoys', i, 'params', 'graph'], message: graphProblem });
    c.members.forEach((m, j) => {
      if (!ids.has(m)) out.push({ path: ['convoys', i, 'members', j], message: `unknown agent '${m}'` });
      const other = inConvoy.get(m);
      if (other) out.push({ path: ['convoys', i, 'members', j], message: `agent '${m}' is already in convoy '${other}'` });
      inConvoy.set(m, c.id);
    });
  });
  s.services.sar.units.forEach((u, i) => {
    if (!ids.has(u)) out.push({ path: ['services', 'sar', 'units', i], message: `unknown agent '${u}'` });
  });
  s.events.forEach((e, i) => {
    if (e.at > s.duration) out.push({ path: ['events', i, 'at'], message: `event at ${e.at} s is after the end (duration ${s.duration} s)` });
    if (e.command && !ids.has(e.command.agent)) out.push({ path: ['events', i, 'command', 'agent'], message: `unknown agent '${e.command.agent}'` });
  });
  if (s.events.some((e) => e.sar) && s.services.sar.units.length === 0 && !s.services.sar.spawn) {
    out.push({ path: ['services', 'sar'], message: 'a sar event needs services.sar.units or services.sar.spawn' });
  }
  return out;
}

/** Reads and parses a scenario file. */
export async function loadScenario(path: string): Promise<Scenario> {
  let text: string;
  try {
    text = await readFile(path, 'utf8');
  } catch (err) {
    throw new ScenarioError(`scenario ${path}: cannot read: ${(err as Error).message}`, []);
  }
  return parseScenario(text, basename(path));
}
