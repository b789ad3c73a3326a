import { describe, expect, expectTypeOf, it } from 'vitest';
import {
  CLIENT_METHODS,
  CLIENT_METHOD_NAMES,
  HUB_METHODS,
  HUB_METHOD_NAMES,
  HUB_SEND_METHODS,
  TOPICS,
  type AgentStateBatch,
  type ClientMethodArg,
  type HubMethodArg,
  type HubMethodArgs,
  type HubMethodName,
  type HubMethodResult,
  type HubSendMethodName,
  type NoFlyZone,
  type StatesRefused,
  type Welcome,
  type WorldSnapshot,
} from '../src/index';

// The method maps are the contract both ends are typed from: these checks hold their shape, at run
// time here and at compile time through `npm run typecheck` (the @ts-expect-error lines must fail).

describe('HUB_METHODS and CLIENT_METHODS', () => {
  it('name every hub method once, each with a named argument schema or none and a named result or none', () => {
    expect(HUB_METHOD_NAMES).toEqual([
      'Hello', 'Subscribe', 'Unsubscribe', 'Announce', 'PublishState', 'PublishStates', 'SendCommand', 'RemoveAgent',
      'ReleaseAgents', 'PublishNoFlyZone', 'PublishSarOperation', 'PublishConvoyPlan', 'PublishConflictAdvisory',
      'PublishVertiport', 'RequestVertiportSlot', 'PublishVertiportSlot', 'GetSnapshot', 'Time', 'UpdateRegion', 'AcquireLease', 'ReleaseLease',
    ]);
    for (const name of HUB_METHOD_NAMES) {
      const { argument, result } = HUB_METHODS[name];
      if (argument) expect(argument.schema.safeParse(undefined).success, `${name} takes an argument`).toBe(false);
      if (result) expect(result.name, name).toMatch(/^[A-Z]\w+$/);
    }
    expect(HUB_METHODS.GetSnapshot.argument).toBeNull();
    expect(HUB_METHODS.Time.result?.name).toBe('HubTime');
  });

  it('mark only the state methods as sent without waiting', () => {
    expect(HUB_SEND_METHODS).toEqual(['PublishState', 'PublishStates']);
  });

  it('hold every topic and the one-connection client methods', () => {
    expect(CLIENT_METHOD_NAMES).toEqual([...Object.keys(TOPICS), 'AdoptAgents', 'StatesRefused']);
    for (const topic of Object.keys(TOPICS) as (keyof typeof TOPICS)[]) expect(CLIENT_METHODS[topic]).toBe(TOPICS[topic]);
  });

  it('infer arguments and results from the map', () => {
    expectTypeOf<HubMethodArg<'PublishStates'>>().toEqualTypeOf<AgentStateBatch>();
    expectTypeOf<HubMethodArg<'Time'>>().toEqualTypeOf<undefined>();
    expectTypeOf<HubMethodArgs<'GetSnapshot'>>().toEqualTypeOf<[]>();
    expectTypeOf<HubMethodResult<'Hello'>>().toEqualTypeOf<Welcome>();
    expectTypeOf<HubMethodResult<'Subscribe'>>().toEqualTypeOf<WorldSnapshot>();
    expectTypeOf<HubMethodResult<'Announce'>>().toEqualTypeOf<{ epoch: number }>();
    expectTypeOf<HubMethodResult<'Time'>>().toEqualTypeOf<number>();
    expectTypeOf<HubMethodResult<'PublishNoFlyZone'>>().toEqualTypeOf<void>();
    expectTypeOf<HubSendMethodName>().toEqualTypeOf<'PublishState' | 'PublishStates'>();
    expectTypeOf<ClientMethodArg<'StatesRefused'>>().toEqualTypeOf<StatesRefused>();
    // A sender may leave out a zone's floor and ceiling (defaults); the handler always gets both.
    const zone: HubMethodArgs<'PublishNoFlyZone'>[0] = { id: 'z', area: { kind: 'circle', center: { lat: 0, lon: 0 }, radius: 1 }, active: true };
    expectTypeOf<HubMethodArg<'PublishNoFlyZone'>>().toEqualTypeOf<NoFlyZone>();
    expect(zone.id).toBe('z');
    // @ts-expect-error a misspelt method name is not a HubMethodName
    const misspelt: HubMethodName = 'PublishState5';
    expect(misspelt).toBe('PublishState5');
    // @ts-expect-error Announce is not sent without waiting
    const announce: HubSendMethodName = 'Announce';
    expect(announce).toBe('Announce');
  });
});
