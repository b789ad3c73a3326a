import type * as THREE from 'three';
import type { SearchTrack } from '../sar';
import { SearchTracks } from '../scene/searchTracks';
import type { ReplayPlayer } from './player';

// SAR units' search tracks at the timeline's time: each active operation's units and their recorded
// waypoint commands, drawn with the live view's SearchTracks; the flown paths start again on a seek.
// The live tracks are hidden meanwhile.

const EVERY_MS = 250;

export class ReplaySearchTracks {
  private tracks = new SearchTracks();
  private seeks = -1;
  private last = 0;
  private readonly live: THREE.Object3D | undefined;

  constructor(private readonly scene: THREE.Scene) {
    this.live = scene.getObjectByName('sar-search-tracks');
    if (this.live) this.live.visible = false;
    this.tracks.group.name = 'sar-search-tracks-replay';
    scene.add(this.tracks.group);
  }

  get count(): number {
    return this.tracks.count;
  }

  update(player: ReplayPlayer, nowMs: number): void {
    if (player.seeks !== this.seeks) {
      this.seeks = player.seeks;
      this.tracks.update([], () => undefined); // drops every line
    } else if (nowMs - this.last < EVERY_MS) return;
    this.last = nowMs;
    this.tracks.update(tracksOf(player), (id) => {
      const p = player.store.get(id)?.state.position;
      return p ? [p[0], p[1], p[2]] : undefined;
    });
  }

  dispose(): void {
    this.tracks.update([], () => undefined);
    this.scene.remove(this.tracks.group);
    if (this.live) this.live.visible = true;
  }
}

/** As the live view has them: the waypoint commands of each active operation's units. */
function tracksOf(player: ReplayPlayer): SearchTrack[] {
  const out: SearchTrack[] = [];
  for (const op of player.world.operations.values()) {
    if (op.status !== 'active') continue;
    for (const unitId of op.units ?? []) {
      const command = player.store.get(unitId)?.command;
      if (command?.kind === 'waypoints') out.push({ operationId: op.id, unitId, waypoints: command.waypoints });
    }
  }
  return out;
}
