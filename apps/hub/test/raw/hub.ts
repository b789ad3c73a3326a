// Starts a hub with the diagnostics hub mapped, in this process, on an ephemeral loopback port.
import { expect } from 'vitest';
import { startHub, type RunningHub, type StartHubOptions } from '../../src/server';
import { RawClient } from './raw-client';

export type TestHub = RunningHub;

/** `signalr` options go to the SignalR layer (short timeouts keep tests fast). */
export async function startDiagHub(signalr: StartHubOptions['signalr'] = {}): Promise<TestHub> {
  return startHub({ port: 0, host: '127.0.0.1', diag: true, signalr });
}

let echoes = 0;

/** An already connected client must still get its Echo answered. */
export async function expectStillServes(witness: RawClient): Promise<void> {
  const value = { witness: ++echoes, text: 'still here' };
  const completion = await witness.invoke('Echo', [value]);
  expect(completion.error).toBeUndefined();
  expect(completion.result).toEqual(value);
}
