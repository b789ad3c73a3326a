import { CamClient } from '@cam/client';
import { PROTOCOL_VERSION, type TopicName, type WorldSnapshot } from '@cam/protocol';
import { McapRecorder, msToNs, type RecorderStats } from './recorder';
import { TOPIC_NAMES } from './schemas';
import { envAccessToken } from '../auth/env-token';

// `cam record --hub URL --out F.mcap`: a viewer of a live hub that records every topic it receives, log time =
// hub time (ms since the Unix epoch, the client's estimate of the hub clock) at receipt. The world as it was when
// recording began (the subscribe snapshot) goes in first, as the announcements, zones, convoys and operations it
// holds, so that a replay starts from a complete world.

/** States arrive one per message (unbatched subscription), so AgentStateBatch is never received. */
const RECORDED: TopicName[] = TOPIC_NAMES.filter((t) => t !== 'AgentStateBatch');

export interface LiveRecordOptions {
  url: string;
  path: string;
  /** Resolves when recording should stop (a signal, a duration). */
  until: Promise<unknown>;
  /** Called once subscribed, with the snapshot's agent count. */
  onReady?: (agents: number) => void;
}

export async function recordHub(options: LiveRecordOptions): Promise<RecorderStats> {
  const recorder = await McapRecorder.create(options.path);
  const started = new Date();
  let client: CamClient | undefined;
  try {
    client = await CamClient.connect({ url: options.url, ownerId: `cam-recorder-${process.pid}`, ownerKind: 'external', name: 'recorder', ...envAccessToken() });
    const c = client;
    const now = () => msToNs(c.hubNow());
    for (const topic of RECORDED) c.on(topic, (value) => recorder.add(topic, value, now()));
    // Every snapshot: the first one, and the one after a reconnect (what changed while away).
    c.onSnapshot((snapshot) => recordSnapshot(recorder, snapshot));
    const first = await c.subscribe({ topics: RECORDED });
    recorder.metadata('cam.run', {
      mode: 'live',
      timeBase: 'hub time, ms since the Unix epoch, at receipt',
      hub: options.url,
      origin: JSON.stringify(first.world.origin),
      started: started.toISOString(),
      protocolVersion: String(PROTOCOL_VERSION),
    });
    recorder.attach('world.json', 'application/json', JSON.stringify(first.world, null, 2), msToNs(first.hubTime));
    options.onReady?.(first.agents.length);
    await options.until;
  } finally {
    await client?.close().catch(() => undefined);
    recorder.metadata('cam.recording', { ended: new Date().toISOString() });
    await recorder.close();
  }
  return recorder.stats;
}

function recordSnapshot(recorder: McapRecorder, snapshot: WorldSnapshot): void {
  const at = msToNs(snapshot.hubTime);
  for (const a of snapshot.agents) {
    recorder.add('AgentAnnouncement', { ...a.announcement, epoch: a.epoch, state: a.state }, at);
    recorder.add('AgentState', a.state, at);
  }
  for (const z of snapshot.zones) recorder.add('NoFlyZone', z, at);
  for (const p of snapshot.convoys) recorder.add('ConvoyPlan', p, at);
  for (const o of snapshot.operations) recorder.add('SarOperation', o, at);
}
