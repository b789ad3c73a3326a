import { describe, expect, expectTypeOf, it } from 'vitest';
import type { AgentState, Welcome, WorldSnapshot } from '@cam/protocol';
import type { CamClient } from '../src/index';

// CamClient.call, send and on are typed from the protocol's maps. These calls are compiled by
// `npm run typecheck` and never run: each @ts-expect-error line must fail to compile.

function calls(client: CamClient, state: AgentState) {
  expectTypeOf(client.call('Hello', { protocolVersion: 1, ownerId: 'o', ownerKind: 'tab' })).resolves.toEqualTypeOf<Welcome>();
  expectTypeOf(client.call('GetSnapshot')).resolves.toEqualTypeOf<WorldSnapshot>();
  expectTypeOf(client.call('Time')).resolves.toEqualTypeOf<number>();
  expectTypeOf(client.call('Announce', { id: 'a', type: 'vtol', ownerId: 'o', ownerKind: 'tab', name: 'A', state })).resolves.toEqualTypeOf<{ epoch: number }>();
  client.send('PublishStates', { states: [state] });
  client.send('PublishState', state);
  client.on('AgentStateBatch', (batch) => expectTypeOf(batch.states).toEqualTypeOf<AgentState[]>());

  // @ts-expect-error a misspelt method name
  void client.call('Helo', { protocolVersion: 1, ownerId: 'o', ownerKind: 'tab' });
  // @ts-expect-error a wrong argument type
  void client.call('Subscribe', { topics: 'AgentState' });
  // @ts-expect-error a missing argument
  void client.call('Announce');
  // @ts-expect-error an argument for a method without one
  void client.call('Time', 1);
  // @ts-expect-error only state methods are sent without waiting
  client.send('Announce', { id: 'a', type: 'vtol', ownerId: 'o', ownerKind: 'tab', name: 'A', state });
  // @ts-expect-error a topic that does not exist
  client.on('AgentStatus', () => undefined);
}

describe('typed client', () => {
  it('compiles the calls above (npm run typecheck checks them)', () => {
    expect(typeof calls).toBe('function');
  });
});
