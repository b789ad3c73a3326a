// Shared pieces of the worker tests: a hub with hand-over on an ephemeral port, worker processes,
// simulated tabs (CamClient connections that own agents), and bounded waits.
import { spawn, type ChildProcess } from 'node:child_process';
import { fileURLToPath } from 'node:url';
import { CamClient, type CamClientOptions } from '@cam/client';
import type { AgentAnnouncement, AgentState, OwnerKind, TopicName, TopicPayload } from '@cam/protocol';
import { WORKER_MAIN } from '@cam/services/processes';
import { within } from '@cam/testing';
import type { HandoverOptions } from '../../../src/cam/handover/index';
import type { RunningHub } from '../../../src/server';
import { connect as connectKeepingToken, startCamHub } from '../../cam/helpers';

const ROOT = fileURLToPath(new URL('../../../../../', import.meta.url));

// The bounded waits are the repository's shared ones.
export { until, within } from '@cam/testing';

export async function startHandoverHub(handover: HandoverOptions = {}): Promise<RunningHub> {
  return startCamHub({ handover });
}

export const hubUrl = (hub: { url: string }) => `${hub.url}/hub`;

/** A simulated tab or program; a later connect with the same ownerId presents the ownerToken of the last (as an app keeps it). */
export function connect(hub: { url: string }, ownerId: string, ownerKind: OwnerKind = 'tab', extra: Partial<CamClientOptions> = {}): Promise<CamClient> {
  return connectKeepingToken(hub, ownerId, ownerKind, { reconnect: false, ...extra });
}

/** The next message of `topic` that matches, within `ms`. */
export function nextEvent<T extends TopicName>(client: CamClient, topic: T, match: (p: TopicPayload<T>) => boolean = () => true, ms = 5_000): Promise<TopicPayload<T>> {
  let off = () => {};
  const got = new Promise<TopicPayload<T>>((resolve) => {
    off = client.on(topic, (p) => {
      if (match(p)) resolve(p);
    });
  });
  return within(got, ms, topic).finally(() => off());
}

export function state(id: string, seq: number, position: [number, number, number], velocity: [number, number, number] = [0, 0, 0]): AgentState {
  return { id, seq, t: seq * 0.1, position, velocity, attitude: [0, 0, 0], mode: 'hold' };
}

export function announcement(id: string, ownerId: string, position: [number, number, number], ownerKind: OwnerKind = 'tab'): AgentAnnouncement {
  return { id, type: 'quadrotor', ownerId, ownerKind, name: id, state: state(id, 0, position) };
}

export interface WorkerProcess {
  readonly child: ChildProcess;
  readonly ownerId: string;
  /** Everything it wrote to stderr. */
  output(): string;
  /** Resolves when it exited. */
  readonly exited: Promise<void>;
  stop(signal?: NodeJS.Signals): Promise<void>;
}

/** Starts `packages/services/src/worker/main.ts` as its own process; resolves when it is connected. */
export async function startWorker(hub: { url: string }, ownerId: string, capacity = 100): Promise<WorkerProcess> {
  const child = spawn(process.execPath, ['--import', 'tsx', WORKER_MAIN, '--hub', hub.url, '--id', ownerId, '--capacity', String(capacity)], {
    cwd: ROOT,
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  let out = '';
  const exited = new Promise<void>((resolve) => child.once('exit', () => resolve()));
  const ready = new Promise<void>((resolve, reject) => {
    child.stderr!.on('data', (chunk: Buffer) => {
      out += chunk.toString();
      if (out.includes(`${ownerId} ready`)) resolve();
    });
    child.stdout!.on('data', (chunk: Buffer) => (out += chunk.toString()));
    void exited.then(() => reject(new Error(`worker ${ownerId} exited before it was ready: ${out}`)));
  });
  await within(ready, 20_000, `worker ${ownerId} to connect`);
  return {
    child,
    ownerId,
    output: () => out,
    exited,
    async stop(signal: NodeJS.Signals = 'SIGTERM') {
      if (child.exitCode !== null || child.signalCode !== null) return;
      child.kill(signal);
      await within(exited, 10_000, `worker ${ownerId} to exit`);
    },
  };
}

/** Destroys the client's WebSocket without a close frame (what a lost network looks like to the hub). */
export function cutSocket(client: CamClient): void {
  type Internals = { connection: { connection: { transport: { _webSocket?: { _socket?: { destroy(): void } } } } } };
  const socket = (client as unknown as Internals).connection.connection.transport._webSocket?._socket;
  if (!socket) throw new Error('cutSocket: the client has no WebSocket to cut (another transport?)');
  socket.destroy();
}
