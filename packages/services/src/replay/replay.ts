import { setImmediate as turn } from 'node:timers/promises';
import { CamClient } from '@cam/client';
import type { AgentAnnouncement, AgentState } from '@cam/protocol';
import { openRecording, type RecordedMessage } from '../record/reader';
import { RecordedWorld } from './world';
import { envAccessToken } from '../auth/env-token';

// `cam replay F.mcap --hub URL`: publishes a recording into a hub as one owner of kind `replay`, paced by the
// recording's log times (times `speed`), so that browsers watch it as if it were live.
//
// What is published: announcements (under the replay's own owner id; the hub gives new epochs), states (each
// one: a new event-loop turn starts before an agent's next state, so the client's batcher never merges two of
// them), removals, zones, convoy plans and SAR operations as recorded. Not published: commands (the replay owns
// the agents and flies them from the recording, not by command), ownership changes (the hub's own), and SAR
// operations still `announced` (a request: a SAR service in the hub would take it on; the recorded `active`
// state follows).

export interface ReplayOptions {
  url: string;
  path: string;
  /** Recording seconds per wall second; default 1. */
  speed?: number;
  /** Start this many seconds after the recording's first message; the world as it was then is published first. */
  from?: number;
  ownerId?: string;
  /** Leave the agents in the hub at the end (a worker adopts them when the replay disconnects). */
  keep?: boolean;
  /** Resolves to stop early. */
  stop?: Promise<unknown>;
  onReady?: (info: { duration: number; agents: number }) => void;
  onProgress?: (t: number, duration: number) => void;
  onWarning?: (message: string) => void;
}

export interface ReplayStats {
  messages: number;
  states: number;
  agents: number;
  /** Recording seconds replayed. */
  replayed: number;
  wallSeconds: number;
  stopped: boolean;
  /** Refusals of fire-and-forget state batches reported by the client (the first few go to onWarning). */
  refused: number;
}

const NS = 1e9;

export async function replay(options: ReplayOptions): Promise<ReplayStats> {
  const speed = options.speed ?? 1;
  if (!(speed > 0)) throw new Error(`replay: speed must be > 0, got ${speed}`);
  const recording = await openRecording(options.path);
  const ownerId = options.ownerId ?? `cam-replay-${process.pid}`;
  let client: CamClient | undefined;
  const epochs = new Map<string, number>();
  const stats: ReplayStats = { messages: 0, states: 0, agents: 0, replayed: 0, wallSeconds: 0, stopped: false, refused: 0 };
  let stopped = false;
  let messagesDone: (() => Promise<void>) | undefined;
  void options.stop?.then(() => (stopped = true));
  try {
    const s = recording.reader.statistics;
    if (!s || s.messageCount === 0n) throw new Error(`replay: ${options.path} has no messages`);
    const start = s.messageStartTime;
    const duration = Number(s.messageEndTime - start) / NS;
    const from = options.from ?? 0;
    if (from < 0 || from > duration) throw new Error(`replay: --from ${from} is outside the recording (0 to ${duration.toFixed(1)} s)`);
    const fromNs = start + BigInt(Math.round(from * NS));

    client = await CamClient.connect({ url: options.url, ownerId, ownerKind: 'replay', name: 'replay', reconnect: false, ...envAccessToken() });
    const c = client;
    c.onError((err) => {
      if (++stats.refused <= 5) options.onWarning?.(err.message);
    });
    let pendingStates = new Set<string>();
    /** Lets the batcher send what is pending before anything that must come after it. */
    const settle = async () => {
      if (pendingStates.size === 0) return;
      await turn();
      pendingStates = new Set();
    };

    const announce = async (a: AgentAnnouncement, state: AgentState) => {
      await settle();
      const { epoch } = await c.announce({ id: a.id, type: a.type, name: a.name, ownerId, ownerKind: 'replay', state: { ...state, epoch: undefined } });
      if (!epochs.has(a.id)) stats.agents++;
      epochs.set(a.id, epoch);
    };
    /** False when the agent already has a state waiting in this turn (the caller settles first). */
    const publishState = (state: AgentState): boolean => {
      const epoch = epochs.get(state.id);
      if (epoch === undefined) return true; // an agent the recording never announced
      if (pendingStates.has(state.id)) return false;
      pendingStates.add(state.id);
      c.publishState({ ...state, epoch });
      stats.states++;
      return true;
    };
    /**
     * States go out synchronously (no await between them, or the client's batcher would send each alone, since
     * it flushes on the next microtask); anything else, or a second state of an agent, first lets them go.
     */
    const publishNow = (m: RecordedMessage): Promise<void> | undefined => {
      if (m.topic === 'AgentState' && publishState(m.value)) return undefined;
      return publish(m);
    };
    const publish = async (m: RecordedMessage) => {
      switch (m.topic) {
        case 'AgentAnnouncement':
          return announce(m.value, m.value.state);
        case 'AgentState':
          await settle();
          publishState(m.value);
          return;
        case 'AgentRemoved':
          if (!epochs.has(m.value.id)) return;
          await settle();
          epochs.delete(m.value.id);
          return c.removeAgent({ id: m.value.id, reason: 'removed' });
        case 'NoFlyZone':
          await settle();
          return c.publishNoFlyZone(m.value);
        case 'ConvoyPlan':
          await settle();
          return c.publishConvoyPlan(m.value);
        case 'SarOperation':
          if (m.value.status === 'announced') return;
          await settle();
          return c.publishSarOperation(m.value);
        default:
          return; // AgentCommand, OwnershipChanged, AgentStateBatch: see above
      }
    };

    // Fast-forward to --from: fold the world, then publish it as it was.
    const world = new RecordedWorld();
    const messages = recording.messages();
    messagesDone = async () => void (await messages.return(undefined));
    let first: RecordedMessage | undefined;
    for (let n = await messages.next(); !n.done; n = await messages.next()) {
      if (n.value.logTime >= fromNs) {
        first = n.value;
        break;
      }
      world.apply(n.value);
    }
    for (const a of world.agents.values()) await announce(a.announcement, a.state);
    for (const z of world.zones.values()) await publish({ topic: 'NoFlyZone', value: z, logTime: fromNs, sequence: 0 });
    for (const p of world.plans.values()) await publish({ topic: 'ConvoyPlan', value: p, logTime: fromNs, sequence: 0 });
    for (const o of world.operations.values()) await publish({ topic: 'SarOperation', value: o, logTime: fromNs, sequence: 0 });
    options.onReady?.({ duration, agents: world.agents.size });

    const wallStart = performance.now();
    const progressEvery = Math.max(1, Math.round(((duration - from) / 200) * NS));
    let nextProgress = fromNs;
    // Messages go out in groups of one log time (a headless tick: every agent's state), read ahead while nothing
    // waits in the batcher, paced as a group, then published without a pause.
    const GROUP = 5_000;
    let lookahead = first;
    while (lookahead && !stopped) {
      const group = [lookahead];
      lookahead = undefined;
      for (let n = await messages.next(); !n.done; n = await messages.next()) {
        if (n.value.logTime !== group[0].logTime || group.length >= GROUP) {
          lookahead = n.value;
          break;
        }
        group.push(n.value);
      }
      // Reading awaited, so the batcher has sent the previous group's states (it flushes on a microtask).
      pendingStates = new Set();
      const at = group[0].logTime;
      const wait = wallStart + Number(at - fromNs) / 1e6 / speed - performance.now();
      if (wait > 1) {
        await settle();
        await new Promise<void>((resolve) => {
          const timer = setTimeout(resolve, wait);
          void options.stop?.then(() => {
            clearTimeout(timer);
            resolve();
          });
        });
      }
      if (stopped) break;
      for (const m of group) {
        const pending = publishNow(m);
        if (pending) await pending;
      }
      stats.messages += group.length;
      stats.replayed = Number(at - fromNs) / NS;
      if (options.onProgress && at >= nextProgress) {
        nextProgress = at + BigInt(progressEvery);
        options.onProgress(from + stats.replayed, duration);
      }
    }
    await settle();
    stats.stopped = stopped;
    stats.wallSeconds = (performance.now() - wallStart) / 1000;
    options.onProgress?.(from + stats.replayed, duration);
    if (!options.keep) for (const id of epochs.keys()) await c.removeAgent({ id, reason: 'removed' }).catch(() => undefined);
    return stats;
  } finally {
    await messagesDone?.();
    await client?.close().catch(() => undefined);
    await recording.close();
  }
}
