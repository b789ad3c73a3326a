import { describe, expect, it } from 'vitest';
import { parseScenario, ScenarioError } from '../src/scenario/load';

const base = {
  name: 'small',
  seed: 1,
  duration: 60,
  world: { origin: { lat: 37.7786, lon: -122.3893 } },
  agents: [
    { id: 'a', type: 'vtol', position: [0, 0, 300] },
    { id: 'b', type: 'vtol', position: [50, 0, 300] },
  ],
  convoys: [{ id: 'c', leader: 'a', members: ['a', 'b'], route: [[0, 0, 300], [1000, 0, 300]], speed: 40 }],
};

function errorOf(text: string, file = 'x.yaml'): ScenarioError {
  try {
    parseScenario(text, file);
  } catch (err) {
    if (err instanceof ScenarioError) return err;
    throw err;
  }
  throw new Error('expected a ScenarioError');
}

describe('scenario schema', () => {
  it('accepts a valid JSON scenario and fills defaults', () => {
    const s = parseScenario(JSON.stringify(base), 'ok.json');
    expect(s.dt).toBe(0.02);
    expect(s.services.convoy.buffer).toBe(200);
    expect(s.convoys[0].arrivalRadius).toBe(100);
  });

  it('takes a convoy coupling and connection graph, and names a bad edge or kind', () => {
    const withGraph = (params: unknown) => JSON.stringify({ ...base, convoys: [{ ...base.convoys[0], params }] }, null, 2);
    const s = parseScenario(withGraph({ coupling: 'sum', graph: { kind: 'edges', edges: [['a', 'b']] } }), 'g.json');
    expect(s.convoys[0].params).toEqual({ coupling: 'sum', graph: { kind: 'edges', edges: [['a', 'b']] } });
    expect(errorOf(withGraph({ graph: { kind: 'edges', edges: [['a', 'z']] } }), 'g.json').issues[0]).toMatch(/convoys\.0\.params\.graph: graph\.edges\.0\.1: 'z' is not a member/);
    expect(errorOf(withGraph({ graph: { kind: 'edges', edges: [['b', 'a']] } }), 'g.json').issues[0]).toMatch(/the leader 'a' hears nobody/);
    expect(errorOf(withGraph({ graph: { kind: 'ring' } }), 'g.json').issues[0]).toMatch(/convoys\.0\.params\.graph\.kind/);
    expect(errorOf(withGraph({ coupling: 'median' }), 'g.json').issues[0]).toMatch(/convoys\.0\.params\.coupling/);
  });

  it('names the YAML line, column and field path of a bad value', () => {
    const yaml = [
      'name: bad',
      'seed: 1',
      'duration: 60',
      'world:',
      '  origin: { lat: 37.7, lon: -122.3 }',
      'agents:',
      '  - id: a',
      '    type: vtol',
      '    position: [0, 0, 300]',
      '  - id: b',
      '    type: helicopter',
      '    position: [0, 0, 300]',
    ].join('\n');
    const err = errorOf(yaml);
    expect(err.issues[0]).toMatch(/^x\.yaml:11:11: agents\.1\.type: /);
  });

  it('names the JSON line of a bad value', () => {
    const text = JSON.stringify({ ...base, duration: -5 }, null, 2);
    const line = text.split('\n').findIndex((l) => l.includes('"duration"')) + 1;
    const err = errorOf(text, 's.json');
    expect(err.issues[0]).toMatch(new RegExp(`^s\\.json:${line}:\\d+: duration: `));
  });

  it('reports a missing field at its parent', () => {
    const err = errorOf('name: x\nseed: 1\nworld:\n  origin: { lat: 1, lon: 2 }\n');
    expect(err.issues.join('\n')).toMatch(/x\.yaml:1:1: duration: /);
  });

  it('checks references: unknown convoy members, leader not a member, unknown fields', () => {
    const bad = { ...base, convoys: [{ ...base.convoys[0], leader: 'z', members: ['a', 'ghost'] }] };
    const err = errorOf(JSON.stringify(bad, null, 1), 'r.json');
    const all = err.issues.join('\n');
    expect(all).toMatch(/convoys\.0\.leader: leader 'z' is not among the members/);
    expect(all).toMatch(/convoys\.0\.members\.1: unknown agent 'ghost'/);
    const clash = errorOf(JSON.stringify({ ...base, agents: [...base.agents, { id: 'traffic-2', type: 'quadrotor', position: [0, 0, 50] }], traffic: { count: 5 } }, null, 1), 'c.json');
    expect(clash.issues.join('\n')).toMatch(/agents\.2\.id: 'traffic-2' is also the id of a traffic agent/);
    const typo = errorOf(JSON.stringify({ ...base, durration: 5 }), 't.json');
    expect(typo.issues[0]).toMatch(/durration/);
  });

  it('rejects an event with no action or two actions, and syntax errors with a line', () => {
    const err = errorOf(JSON.stringify({ ...base, events: [{ at: 5 }] }, null, 1), 'e.json');
    expect(err.issues[0]).toMatch(/events\.0: an event needs exactly one of/);
    const syntax = errorOf('name: [unclosed\nseed: 1\n', 'y.yaml');
    expect(syntax.message).toMatch(/y\.yaml:\d+:\d+/);
  });
});
