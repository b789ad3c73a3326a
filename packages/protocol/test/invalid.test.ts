import { describe, expect, it } from 'vitest';
import { CLIENT_METHODS, HUB_METHODS, TOPICS, validate } from '../src/index';
import { EXAMPLES } from '../scripts/examples';
import { generateSchemas } from '../scripts/outputs';
import { checkJsonSchema } from './json-schema-check';

// Bad messages of every topic are refused with `<Topic>: <field path>: <problem>`, and (where JSON can say it)
// the exported JSON Schema refuses them too, so non-TypeScript clients can check before sending.

type Json = Record<string, unknown>;

interface Case {
  what: string;
  value: unknown;
  /** The field path the error must name. */
  path: string;
  /** A fragment of the problem text. */
  problem?: RegExp;
  /** False for rules JSON Schema cannot express (refinements, non-JSON values like NaN). */
  jsonSchema?: boolean;
}

const SCHEMAS: Record<string, import('zod').ZodType> = {
  ...TOPICS,
  Hello: HUB_METHODS.Hello.argument.schema,
  Subscription: HUB_METHODS.Subscribe.argument.schema,
  ReleaseAgents: HUB_METHODS.ReleaseAgents.argument.schema,
  RegionUpdate: HUB_METHODS.UpdateRegion.argument.schema,
  AdoptAgents: CLIENT_METHODS.AdoptAgents,
  StatesRefused: CLIENT_METHODS.StatesRefused,
};

function base(name: string, index = 0): Json {
  return structuredClone(EXAMPLES[name][index]) as Json;
}

/** A copy of the named example with `path` (dotted) set to `value`, or deleted when value is undefined. */
function withField(name: string, path: string, value: unknown, index = 0): Json {
  const copy = base(name, index);
  const keys = path.split('.');
  let node = copy as Record<string, unknown>;
  for (const key of keys.slice(0, -1)) node = node[key] as Record<string, unknown>;
  const last = keys[keys.length - 1];
  if (value === undefined) delete node[last];
  else node[last] = value;
  return copy;
}

const longId = 'x'.repeat(129);
const state = base('AgentState');

const CASES: Record<string, Case[]> = {
  AgentState: [
    { what: 'NaN in position', value: withField('AgentState', 'position', [0, Number.NaN, 0]), path: 'position.1', problem: /NaN/, jsonSchema: false },
    { what: 'Infinity in velocity', value: withField('AgentState', 'velocity', [Infinity, 0, 0]), path: 'velocity.0', jsonSchema: false },
    { what: 'a string in attitude', value: withField('AgentState', 'attitude', [0, 'up', 0]), path: 'attitude.1', problem: /expected number/ },
    { what: 'a position of two numbers', value: withField('AgentState', 'position', [1, 2]), path: 'position', problem: />=3/ },
    { what: 'a position of four numbers', value: withField('AgentState', 'position', [1, 2, 3, 4]), path: 'position', problem: /<=3/ },
    { what: 'no mode', value: withField('AgentState', 'mode', undefined), path: 'mode' },
    { what: 'an unknown mode', value: withField('AgentState', 'mode', 'barrel-roll'), path: 'mode', problem: /expected one of/ },
    { what: 'a negative seq', value: withField('AgentState', 'seq', -1), path: 'seq', problem: />=0/ },
    { what: 'a fractional seq', value: withField('AgentState', 'seq', 1.5), path: 'seq', problem: /int/ },
    { what: 'a negative time', value: withField('AgentState', 't', -0.1), path: 't' },
    { what: 'an id with a space', value: withField('AgentState', 'id', 'vtol 1'), path: 'id', problem: /letters, digits/ },
    { what: 'an empty id', value: withField('AgentState', 'id', ''), path: 'id' },
    { what: 'an id of 129 characters', value: withField('AgentState', 'id', longId), path: 'id', problem: /<=128/ },
    { what: 'a negative epoch', value: withField('AgentState', 'epoch', -1), path: 'epoch' },
    { what: 'null instead of a message', value: null, path: '(message)', problem: /expected object/ },
    { what: 'an array instead of a message', value: [state], path: '(message)' },
  ],
  AgentStateBatch: [
    { what: 'no states', value: { states: [] }, path: 'states', problem: />=1/ },
    { what: '5001 states', value: { states: Array.from({ length: 5_001 }, () => state) }, path: 'states', problem: /<=5000/ },
    { what: 'a bad state inside', value: { states: [state, { ...state, position: [0, 0, 'high'] }] }, path: 'states.1.position.2' },
    { what: 'states not an array', value: { states: state }, path: 'states' },
  ],
  AgentAnnouncement: [
    { what: 'an unknown vehicle type', value: withField('AgentAnnouncement', 'type', 'blimp'), path: 'type', problem: /"vtol"\|"quadrotor"/ },
    { what: 'an unknown owner kind', value: withField('AgentAnnouncement', 'ownerKind', 'alien'), path: 'ownerKind' },
    { what: 'an empty name', value: withField('AgentAnnouncement', 'name', ''), path: 'name' },
    { what: 'a name of 81 characters', value: withField('AgentAnnouncement', 'name', 'n'.repeat(81)), path: 'name' },
    { what: 'a bad initial state', value: withField('AgentAnnouncement', 'state.velocity', [0, 0]), path: 'state.velocity' },
    { what: 'a bad owner id', value: withField('AgentAnnouncement', 'ownerId', 'tab/1'), path: 'ownerId' },
  ],
  AgentCommand: [
    { what: 'an unknown command kind', value: withField('AgentCommand', 'command', { kind: 'teleport' }), path: 'command.kind', problem: /discriminator/ },
    { what: 'a command without kind', value: withField('AgentCommand', 'command', { altitude: 10 }), path: 'command.kind' },
    { what: 'empty waypoints', value: withField('AgentCommand', 'command.waypoints', []), path: 'command.waypoints', problem: />=1/ },
    { what: 'a waypoint with NaN', value: withField('AgentCommand', 'command.waypoints', [[0, 0, Number.NaN]]), path: 'command.waypoints.0.2', jsonSchema: false },
    { what: 'a speed above 150 m/s', value: withField('AgentCommand', 'command.speed', 151), path: 'command.speed', problem: /<=150/ },
    { what: 'a zero tolerance', value: withField('AgentCommand', 'command.tolerance', 0), path: 'command.tolerance', problem: />0/ },
    { what: 'takeoff to 0 m', value: withField('AgentCommand', 'command', { kind: 'takeoff', altitude: 0 }), path: 'command.altitude' },
    { what: 'takeoff above 3000 m', value: withField('AgentCommand', 'command', { kind: 'takeoff', altitude: 3_001 }), path: 'command.altitude' },
    { what: 'a climb rate of 31 m/s', value: withField('AgentCommand', 'command', { kind: 'attitude', attitude: [0, 0, 0], climbRate: 31 }), path: 'command.climbRate' },
    { what: 'convoy without convoyId', value: withField('AgentCommand', 'command', { kind: 'convoy' }), path: 'command.convoyId' },
    { what: 'no issuer', value: withField('AgentCommand', 'issuedBy', undefined), path: 'issuedBy' },
    { what: 'a bad agent id', value: withField('AgentCommand', 'agentId', 'a b'), path: 'agentId' },
  ],
  AgentRemoved: [
    { what: 'an unknown reason', value: withField('AgentRemoved', 'reason', 'crashed'), path: 'reason' },
    { what: 'a bad id', value: withField('AgentRemoved', 'id', longId), path: 'id' },
    { what: 'a number as id', value: withField('AgentRemoved', 'id', 7), path: 'id', problem: /expected string/ },
  ],
  OwnershipChanged: [
    { what: 'epoch 0 (epochs of a change are positive)', value: withField('OwnershipChanged', 'epoch', 0), path: 'epoch', problem: />0/ },
    { what: 'a fractional epoch', value: withField('OwnershipChanged', 'epoch', 2.5), path: 'epoch' },
    { what: 'an unknown reason', value: withField('OwnershipChanged', 'reason', 'stolen'), path: 'reason' },
    { what: 'an unknown owner kind', value: withField('OwnershipChanged', 'ownerKind', 'robot'), path: 'ownerKind' },
  ],
  NoFlyZone: [
    { what: 'a negative radius', value: withField('NoFlyZone', 'area.radius', -5), path: 'area.radius', problem: />0/ },
    { what: 'a radius above 50 km', value: withField('NoFlyZone', 'area.radius', 50_001), path: 'area.radius' },
    { what: 'the ceiling below the floor', value: { ...base('NoFlyZone'), floor: 300, ceiling: 100 }, path: 'ceiling', problem: /ceiling must be above floor/, jsonSchema: false },
    { what: 'the ceiling equal to the floor', value: { ...base('NoFlyZone'), floor: 100, ceiling: 100 }, path: 'ceiling', jsonSchema: false },
    { what: 'a floor default above a low ceiling', value: { ...base('NoFlyZone'), floor: undefined, ceiling: -10 }, path: 'ceiling', jsonSchema: false },
    { what: 'a latitude of 91', value: withField('NoFlyZone', 'area.center.lat', 91), path: 'area.center.lat', problem: /<=90/ },
    { what: 'a longitude of -181', value: withField('NoFlyZone', 'area.center.lon', -181), path: 'area.center.lon' },
    { what: 'an unknown area kind', value: withField('NoFlyZone', 'area', { kind: 'hexagon' }), path: 'area.kind' },
    { what: 'a polygon of two points', value: withField('NoFlyZone', 'area.points', [{ lat: 1, lon: 1 }, { lat: 2, lon: 2 }], 1), path: 'area.points', problem: />=3/ },
    { what: 'a floor below -500 m', value: withField('NoFlyZone', 'floor', -501), path: 'floor' },
    { what: 'no active flag', value: withField('NoFlyZone', 'active', undefined), path: 'active' },
  ],
  SarOperation: [
    { what: 'coverage above 1', value: withField('SarOperation', 'coverage', 1.5), path: 'coverage', problem: /<=1/ },
    { what: 'an unknown status', value: withField('SarOperation', 'status', 'paused'), path: 'status' },
    { what: '65 units', value: withField('SarOperation', 'units', Array.from({ length: 65 }, (_, i) => `q-${i}`)), path: 'units' },
    { what: 'an empty name', value: withField('SarOperation', 'name', ''), path: 'name' },
    { what: 'a negative window start', value: withField('SarOperation', 'start', -1), path: 'start' },
    { what: 'a negative area radius', value: withField('SarOperation', 'area.radius', -1), path: 'area.radius' },
  ],
  ConvoyPlan: [
    { what: 'a route of one point', value: withField('ConvoyPlan', 'route', [[0, 0, 100]]), path: 'route', problem: />=2/ },
    { what: 'no members', value: withField('ConvoyPlan', 'members', []), path: 'members' },
    { what: 'a negative beta', value: withField('ConvoyPlan', 'params.beta', -0.1), path: 'params.beta' },
    { what: 'sigma 0', value: withField('ConvoyPlan', 'params.sigma', 0), path: 'params.sigma' },
    { what: 'speed 0', value: withField('ConvoyPlan', 'speed', 0), path: 'speed' },
    { what: 'an unknown status', value: withField('ConvoyPlan', 'status', 'lost'), path: 'status' },
    { what: 'a negative revision', value: withField('ConvoyPlan', 'revision', -1), path: 'revision' },
    { what: 'a bad member id', value: withField('ConvoyPlan', 'members', ['vtol-2', 'vtol 3']), path: 'members.1' },
  ],
  AgentStateFrame: [
    { what: 'no frame', value: withField('AgentStateFrame', 'frame', undefined), path: 'frame' },
    { what: 'a number for the frame', value: withField('AgentStateFrame', 'frame', 12), path: 'frame' },
    { what: 'frame text that is not base64', value: withField('AgentStateFrame', 'frame', 'not base64!'), path: 'frame', jsonSchema: false },
  ],
  RegionUpdate: [
    { what: 'a region that is a string', value: withField('RegionUpdate', 'region', 'everywhere'), path: 'region' },
    { what: 'a box with max below min', value: withField('RegionUpdate', 'region.max.1', -3000), path: 'region.max.1', problem: /at least min/, jsonSchema: false },
    { what: 'an unknown kind', value: withField('RegionUpdate', 'region.kind', 'sphere'), path: 'region.kind' },
    { what: 'a circle of radius 0', value: { region: { kind: 'circle', center: [0, 0], radius: 0 } }, path: 'region.radius' },
  ],
  ConflictAdvisory: [
    { what: 'rpz 0', value: withField('ConflictAdvisory', 'rpz', 0), path: 'rpz' },
    { what: 'a negative dcpa', value: withField('ConflictAdvisory', 'conflicts.0.dcpa', -1), path: 'conflicts.0.dcpa' },
    // the schema says type [number, null]; the checker here reads only single types
    { what: 'a string tin', value: withField('ConflictAdvisory', 'conflicts.1.tin', 'never'), path: 'conflicts.1.tin', jsonSchema: false },
    { what: 'a 2-vector resolution velocity', value: withField('ConflictAdvisory', 'resolutions.0.velocity', [1, 2]), path: 'resolutions.0.velocity' },
    { what: 'no resuming list', value: withField('ConflictAdvisory', 'resuming', undefined), path: 'resuming' },
  ],
  Vertiport: [
    { what: 'no pads', value: withField('Vertiport', 'pads', []), path: 'pads', problem: />=1/ },
    { what: 'an unknown pad status', value: withField('Vertiport', 'pads.1.status', 'flooded'), path: 'pads.1.status' },
    { what: 'a zero landing occupancy', value: withField('Vertiport', 'landingOccupancy', 0), path: 'landingOccupancy' },
    { what: 'a latitude of 91', value: withField('Vertiport', 'position.lat', 91), path: 'position.lat' },
    { what: 'a holding radius of 5 m', value: withField('Vertiport', 'holding.radius', 5), path: 'holding.radius' },
  ],
  VertiportSlotRequest: [
    { what: 'an unknown operation', value: withField('VertiportSlotRequest', 'operation', 'taxi'), path: 'operation' },
    { what: 'a negative eta', value: withField('VertiportSlotRequest', 'eta', -1), path: 'eta' },
    { what: 'a group of 0', value: withField('VertiportSlotRequest', 'group', { id: 'c1', size: 0 }), path: 'group.size' },
  ],
  VertiportSlot: [
    { what: 'an unknown status', value: withField('VertiportSlot', 'status', 'maybe'), path: 'status' },
    { what: 'a negative delay', value: withField('VertiportSlot', 'delay', -3), path: 'delay' },
    { what: 'no revision', value: withField('VertiportSlot', 'revision', undefined), path: 'revision' },
  ],
  Hello: [
    { what: 'protocol version 0', value: withField('Hello', 'protocolVersion', 0), path: 'protocolVersion' },
    { what: 'no owner id', value: withField('Hello', 'ownerId', undefined), path: 'ownerId' },
    { what: 'capacity above 100000', value: withField('Hello', 'capacity', 100_001), path: 'capacity' },
    { what: 'null for an optional name', value: withField('Hello', 'name', null), path: 'name', problem: /received null/ },
  ],
  ReleaseAgents: [
    { what: 'no ids', value: { ids: [] }, path: 'ids', problem: />=1/ },
    { what: 'a bad id', value: { ids: ['vtol-1', 'vtol 2'] }, path: 'ids.1' },
    { what: 'ids not an array', value: { ids: 'vtol-1' }, path: 'ids' },
  ],
  AdoptAgents: [
    { what: 'no agents', value: withField('AdoptAgents', 'agents', []), path: 'agents' },
    { what: 'an unknown reason', value: withField('AdoptAgents', 'reason', 'stolen'), path: 'reason' },
    { what: 'a bad state inside', value: withField('AdoptAgents', 'agents.0.state.position', [0, 0]), path: 'agents.0.state.position' },
    { what: 'a negative receivedAt', value: withField('AdoptAgents', 'agents.0.receivedAt', -1), path: 'agents.0.receivedAt' },
    { what: 'no hubTime', value: withField('AdoptAgents', 'hubTime', undefined), path: 'hubTime' },
  ],
  StatesRefused: [
    { what: 'a method that carries no states', value: withField('StatesRefused', 'method', 'Announce'), path: 'method' },
    { what: 'an unknown reason', value: withField('StatesRefused', 'reason', 'rude'), path: 'reason' },
    { what: 'no message', value: withField('StatesRefused', 'message', undefined), path: 'message' },
    { what: 'a bad agent id', value: withField('StatesRefused', 'agentIds.0', 'vtol 1'), path: 'agentIds.0' },
  ],
  Subscription: [
    { what: 'no topics', value: { topics: [] }, path: 'topics' },
    { what: 'an unknown topic', value: { topics: ['AgentState', 'Weather'] }, path: 'topics.1', problem: /expected one of/ },
    { what: 'a bad agent id filter', value: { topics: ['AgentState'], agentIds: [''] }, path: 'agentIds.0' },
    { what: 'batched not a boolean', value: { topics: ['AgentState'], batched: 'yes' }, path: 'batched' },
  ],
};

const jsonSchemas = new Map(generateSchemas().map((s) => [s.entry.name, s.document]));

describe('invalid messages', () => {
  it('cover every topic', () => {
    for (const topic of Object.keys(TOPICS)) expect(CASES[topic]?.length ?? 0, topic).toBeGreaterThanOrEqual(3);
  });

  for (const [name, cases] of Object.entries(CASES)) {
    describe(name, () => {
      for (const c of cases) {
        it(`refuses ${c.what}, naming ${c.path}`, () => {
          const result = validate(name, SCHEMAS[name], c.value);
          expect(result.ok).toBe(false);
          if (result.ok) return;
          const first = result.error.slice(`${name}: `.length).split('; ')[0];
          expect(result.error.startsWith(`${name}: `), result.error).toBe(true);
          expect(first.startsWith(`${c.path}: `), result.error).toBe(true);
          if (c.problem) expect(first, result.error).toMatch(c.problem);
        });
        if (c.jsonSchema !== false) {
          it(`the JSON Schema refuses ${c.what} too`, () => {
            const doc = jsonSchemas.get(name);
            expect(doc).toBeDefined();
            const asJson = JSON.parse(JSON.stringify(c.value)) as never;
            expect(checkJsonSchema(doc as never, asJson)).not.toEqual([]);
          });
        }
      }
    });
  }

  it('lists at most three problems, each with its own path', () => {
    const bad = { id: '', seq: -1, t: -1, position: [Number.NaN, 0, 0], velocity: [], attitude: null, mode: 'x' };
    const result = validate('AgentState', TOPICS.AgentState, bad);
    expect(result.ok).toBe(false);
    if (result.ok) return;
    const problems = result.error.slice('AgentState: '.length).split('; ');
    expect(problems).toHaveLength(3);
    for (const p of problems) expect(p).toMatch(/^[\w.]+: \S/);
  });
});
