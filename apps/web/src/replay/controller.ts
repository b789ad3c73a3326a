import type { App } from '../app';
import type { Renderer } from '../render';
import { ReplayPlayer } from './player';
import { loadRecording } from './recording';
import { ReplaySearchTracks } from './searchTracks';

// Opening and closing a recording: while one is open the tab is a viewer of the file. Its hub link
// is closed (nothing is published; the hub hands this tab's agents over as for a closed tab), the
// renderer and the metrics panel show the recording; closing it connects to the hub again.

/** Where the recording's figures are plotted (the metrics panel). */
export interface ReplayPlot {
  setReplay(player: ReplayPlayer | null): void;
}

export class ReplayController {
  player: ReplayPlayer | null = null;
  tracks: ReplaySearchTracks | null = null;
  private readonly listeners = new Set<() => void>();

  constructor(
    private readonly app: App,
    private readonly renderer: Renderer,
    private readonly metrics: ReplayPlot,
  ) {}

  /** Called when a recording is opened or closed. */
  onChange(l: () => void): () => void {
    this.listeners.add(l);
    return () => this.listeners.delete(l);
  }

  /** Opens a recording from its bytes, a File or a URL; resolves when it is shown. */
  async open(source: Uint8Array | ArrayBuffer | Blob | string, name = typeof source === 'string' ? source : 'recording'): Promise<void> {
    const bytes = await toBytes(source);
    const recording = await loadRecording(bytes);
    if (recording.agents.size === 0 && recording.world.length === 0) throw new Error(`replay: ${name} holds no agents or world messages`);
    if (!this.player) await this.app.link.stop();
    const player = new ReplayPlayer(recording);
    this.player = player;
    this.tracks?.dispose();
    const tracks = new ReplaySearchTracks(this.renderer.stage.scene);
    this.tracks = tracks;
    this.renderer.setSource({
      store: player.store,
      world: player.world,
      tick: (now) => {
        player.tick(now);
        tracks.update(player, now);
      },
    });
    this.metrics.setReplay(this.player);
    this.app.events.add('connection', `replaying ${name}: ${recording.agents.size} agents, ${recording.duration.toFixed(1)} s, ${recording.messages} messages (hub link closed)`);
    for (const l of this.listeners) l();
  }

  /** Closes the recording and goes back to the live world. */
  close(): void {
    if (!this.player) return;
    this.player.pause();
    this.player = null;
    this.tracks?.dispose();
    this.tracks = null;
    this.renderer.setSource(null);
    this.metrics.setReplay(null);
    this.app.link.restart();
    this.app.events.add('connection', 'replay closed: back to live');
    for (const l of this.listeners) l();
  }

  require(): ReplayPlayer {
    if (!this.player) throw new Error('replay: no recording is open (replay.open(bytes | url) first)');
    return this.player;
  }
}

async function toBytes(source: Uint8Array | ArrayBuffer | Blob | string): Promise<Uint8Array> {
  if (source instanceof Uint8Array) return source;
  if (source instanceof ArrayBuffer) return new Uint8Array(source);
  if (source instanceof Blob) return new Uint8Array(await source.arrayBuffer());
  const res = await fetch(source);
  if (!res.ok) throw new Error(`replay: ${source}: HTTP ${res.status}`);
  return new Uint8Array(await res.arrayBuffer());
}
