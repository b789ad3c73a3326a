import { McapIndexedReader, type IReadable } from '@mcap/core';
import { decompress } from 'fzstd';
import type { AgentAnnouncement, AgentState, Command, ConvoyPlan, NoFlyZone, SarOperation } from '@cam/protocol';

// A CAM recording (MCAP) read whole in the browser with @mcap/core's indexed reader, chunk CRCs
// checked. zstd chunks are inflated by fzstd (pure JS: the recorder's wasm codec is Node-only),
// lz4 is not supported. Times are seconds since the first message (MCAP log time).

export interface AgentTrack {
  announcement: AgentAnnouncement;
  /** Log times (s) of `states`, ascending. */
  times: number[];
  states: AgentState[];
  /** When the agent was removed, if it was. */
  removedAt?: number;
}

export type WorldMessage =
  | { t: number; topic: 'NoFlyZone'; value: NoFlyZone }
  | { t: number; topic: 'SarOperation'; value: SarOperation }
  | { t: number; topic: 'ConvoyPlan'; value: ConvoyPlan }
  | { t: number; topic: 'AgentCommand'; value: { agentId: string; command: Command } };

export interface LoadedRecording {
  /** Log time of the first message, ns (absolute: sim time for headless runs, hub time for live ones). */
  startNs: bigint;
  duration: number;
  agents: Map<string, AgentTrack>;
  /** Zones, operations, convoy plans and commands in log-time order. */
  world: WorldMessage[];
  /** Distinct log times (s) at which states were recorded, ascending: the recording's sampling grid. */
  stateTimes: number[];
  messages: number;
  metadata: Record<string, string>;
  report?: unknown;
}

class BytesReadable implements IReadable {
  constructor(private readonly bytes: Uint8Array) {}
  async size(): Promise<bigint> {
    return BigInt(this.bytes.byteLength);
  }
  async read(offset: bigint, size: bigint): Promise<Uint8Array> {
    const start = Number(offset);
    const end = start + Number(size);
    if (end > this.bytes.byteLength) throw new Error(`recording: read past the end of the file (byte ${end} of ${this.bytes.byteLength})`);
    return this.bytes.subarray(start, end);
  }
}

const text = new TextDecoder();

export async function loadRecording(bytes: Uint8Array): Promise<LoadedRecording> {
  let reader: McapIndexedReader;
  try {
    reader = await McapIndexedReader.Initialize({
      readable: new BytesReadable(bytes),
      decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
    });
  } catch (err) {
    throw new Error(`recording: not a readable MCAP file (${(err as Error).message})`);
  }
  const topics = new Map<number, string>();
  for (const [id, c] of reader.channelsById) topics.set(id, c.topic);
  const startNs = reader.statistics?.messageStartTime ?? 0n;
  const seconds = (ns: bigint) => Number(ns - startNs) / 1e9;
  const agents = new Map<string, AgentTrack>();
  const world: WorldMessage[] = [];
  const grid: number[] = [];
  let messages = 0;
  let last = 0;
  const onState = (t: number, s: AgentState) => {
    const track = agents.get(s.id);
    if (!track) return; // a state before its announcement: the live view ignores it too
    if (track.times.length > 0 && t < track.times[track.times.length - 1]) return;
    track.times.push(t);
    track.states.push(s);
    if (grid.length === 0 || grid[grid.length - 1] !== t) grid.push(t);
  };
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    messages++;
    const t = seconds(m.logTime);
    last = Math.max(last, t);
    const topic = topics.get(m.channelId);
    const value = JSON.parse(text.decode(m.data)) as unknown;
    switch (topic) {
      case 'AgentAnnouncement': {
        const a = value as AgentAnnouncement;
        const track = agents.get(a.id);
        if (track) {
          track.announcement = a;
          delete track.removedAt;
        } else agents.set(a.id, { announcement: a, times: [], states: [] });
        onState(t, a.state);
        break;
      }
      case 'AgentState':
        onState(t, value as AgentState);
        break;
      case 'AgentStateBatch':
        for (const s of (value as { states: AgentState[] }).states) onState(t, s);
        break;
      case 'AgentRemoved': {
        const track = agents.get((value as { id: string }).id);
        if (track) track.removedAt = t;
        break;
      }
      case 'NoFlyZone':
      case 'SarOperation':
      case 'ConvoyPlan':
      case 'AgentCommand':
        world.push({ t, topic, value } as WorldMessage);
        break;
      default:
        break; // other topics (ownership, weather, conflicts...) are not drawn from recordings
    }
  }
  const metadata: Record<string, string> = {};
  for await (const md of reader.readMetadata({})) for (const [k, v] of md.metadata) metadata[`${md.name}.${k}`] = v;
  let report: unknown;
  for await (const a of reader.readAttachments({ name: 'report.json', validateCrcs: true })) report = JSON.parse(text.decode(a.data));
  return { startNs, duration: last, agents, world, stateTimes: grid, messages, metadata, report };
}
