import { describe, expect, it } from 'vitest';
import type { AgentCommand, AgentState, SarOperation } from '@cam/protocol';
import { SarService } from '../src/services/sar';
import type { ServiceBus } from '../src/services/bus';

// An operator may name the quadrotors to task in the announcement (the web app's SAR panel sends
// the selected ones); the service prefers them to its configured or spawned units.

const origin = { lat: 37.7786, lon: -122.3893, alt: 0 };
const state = (id: string): AgentState => ({ id, seq: 1, t: 0, position: [0, -400, 40], velocity: [0, 0, 0], attitude: [0, 0, 0], mode: 'hold' });

function bus(known: string[]) {
  const commands: AgentCommand[] = [];
  const ops: SarOperation[] = [];
  const spawned: string[] = [];
  const b: ServiceBus = {
    ownerId: 'svc',
    origin,
    now: () => 100,
    state: (id) => (known.includes(id) || spawned.includes(id) ? state(id) : undefined),
    publishConvoyPlan: () => undefined,
    publishNoFlyZone: () => undefined,
    publishSarOperation: (op) => ops.push(op),
    sendCommand: (c) => commands.push(c),
    spawnUnits: (ids) => spawned.push(...ids),
    warn: () => undefined,
  };
  return { b, commands, ops, spawned };
}

const options = { swath: 40, overlap: 0.2, altitude: 60, altitudeStep: 10, speed: 12, units: [] as string[], spawn: { count: 4 }, zoneMargin: 0, floor: 0, ceiling: 1000, reportEvery: 5 };
const announced = (units?: string[]): SarOperation => ({ id: 'op', name: 'op', area: { kind: 'circle', center: { lat: origin.lat, lon: origin.lon }, radius: 150 }, status: 'announced', ...(units ? { units } : {}) });

describe('SAR units named in the announcement', () => {
  it('tasks the named quadrotors that exist, and spawns none', () => {
    const { b, commands, ops, spawned } = bus(['q1', 'q2', 'q3']);
    new SarService(b, options).onOperation(announced(['q1', 'q3', 'ghost']));
    expect(spawned).toEqual([]);
    expect(ops[0]).toMatchObject({ status: 'active', units: ['q1', 'q3'] });
    expect(commands.map((c) => c.agentId)).toEqual(['q1', 'q3']);
    expect(commands.every((c) => c.command.kind === 'waypoints')).toBe(true);
  });

  it('without named units (or none known) it uses its own', () => {
    const { b, ops, spawned } = bus([]);
    new SarService(b, options).onOperation(announced(['ghost']));
    expect(spawned).toHaveLength(4);
    expect(ops[0].units).toEqual(spawned);
  });
});
