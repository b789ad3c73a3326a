import { StateFrameDecoder, type AgentAnnouncement, type AgentRemoved, type FlightMode, type WorldSnapshot } from '@cam/protocol';

// Compact state frames at a subscriber: the decoder's typed columns plus the handle -> id map,
// kept from the snapshots and announcements the client receives and forgotten on removals (a hub
// gives a removed agent's handle to another agent later, in that agent's announcement). Nothing here
// allocates per state.

/** A decoded frame: columns 0..count-1 (vectors 3 per state), valid only during the handler call. */
export interface StateFrame {
  readonly count: number;
  readonly handle: Uint32Array;
  readonly seq: Uint32Array;
  readonly epoch: Uint32Array;
  readonly mode: Uint8Array;
  readonly t: Float64Array;
  readonly position: Float32Array;
  readonly velocity: Float32Array;
  readonly attitude: Float32Array;
  /** Hub time at which the hub built the frame, ms. */
  readonly hubTime: number;
  /** The agent id of state i (undefined for a handle this client was never told of). */
  idOf(i: number): string | undefined;
  /** The flight mode of state i. */
  modeOf(i: number): FlightMode;
}

export class StateFrames {
  readonly decoder = new StateFrameDecoder();
  /** Frames dropped because they came from another handle space (another hub process). */
  foreign = 0;
  /** handle -> id (as long as the hub's highest handle, which stays within its live agents and those cooling off). */
  private ids: (string | undefined)[] = [];
  /** id -> handle, so a removal forgets its handle. */
  private readonly handles = new Map<string, number>();
  private space: number | undefined;
  private readonly view: StateFrame;

  constructor() {
    const d = this.decoder;
    const ids = () => this.ids;
    this.view = {
      get count() { return d.count; },
      get handle() { return d.handle; },
      get seq() { return d.seq; },
      get epoch() { return d.epoch; },
      get mode() { return d.mode; },
      get t() { return d.t; },
      get position() { return d.position; },
      get velocity() { return d.velocity; },
      get attitude() { return d.attitude; },
      get hubTime() { return d.hubTime; },
      idOf: (i: number) => ids()[d.handle[i]],
      modeOf: (i: number) => d.modeOf(i),
    };
  }

  /** A snapshot starts a handle space: the map is rebuilt from its entries. */
  snapshot(snapshot: WorldSnapshot): void {
    if (snapshot.handleSpace !== undefined && snapshot.handleSpace !== this.space) {
      this.space = snapshot.handleSpace;
      this.ids = [];
      this.handles.clear();
    }
    for (const entry of snapshot.agents) {
      const handle = entry.handle ?? entry.announcement.handle;
      if (handle !== undefined) this.name(handle, entry.announcement.id);
    }
  }

  /** An announcement names its agent's handle, which may have been another (removed) agent's. */
  announced(announcement: AgentAnnouncement): void {
    if (announcement.handle !== undefined) this.name(announcement.handle, announcement.id);
  }

  /** A removed agent's handle names nobody until an announcement gives it again. */
  removed(removal: Pick<AgentRemoved, 'id'>): void {
    const handle = this.handles.get(removal.id);
    if (handle === undefined) return;
    this.handles.delete(removal.id);
    if (this.ids[handle] === removal.id) this.ids[handle] = undefined;
  }

  /** Handles that name an agent. */
  get size(): number {
    return this.handles.size;
  }

  /** The id a handle names, if known. */
  idOf(handle: number): string | undefined {
    return this.ids[handle];
  }

  private name(handle: number, id: string): void {
    const was = this.ids[handle];
    if (was !== undefined && was !== id && this.handles.get(was) === handle) this.handles.delete(was);
    const old = this.handles.get(id);
    if (old !== undefined && old !== handle && this.ids[old] === id) this.ids[old] = undefined;
    this.ids[handle] = id;
    this.handles.set(id, handle);
  }

  /** Decodes a frame's bytes (bin or base64 text); undefined for a frame of another handle space. */
  decode(frame: Uint8Array | string): StateFrame | undefined {
    this.decoder.decode(frame);
    if (this.space !== undefined && this.decoder.handleSpace !== this.space) {
      this.foreign++;
      return undefined;
    }
    return this.view;
  }
}
