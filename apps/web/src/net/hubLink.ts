import { CamClient, type CamStatus } from '@cam/client';
import type { TopicName, WorldSnapshot } from '@cam/protocol';
import { keepOwnerToken, readOwnerToken } from '../identity';
import { currentToken, storeToken, takeTokenFromUrl } from './token';
import { fetchWhoAmI, type WhoAmI } from './whoami';
import { ViewRegion, regionFor, type Vec } from './viewRegion';

// Keeps this tab connected to the CAM hub. The SignalR client lives on the main thread: remote
// states go straight to the renderer without a second postMessage hop, and __cam.command() can
// hand the hub's own error back to its caller. The simulation worker is bound to this client by
// an AgentLink on the main thread (SimBridge is its host), so the tab holds one connection.
// CamClient reconnects by itself after a lost connection; this adds the first connection (and a
// new one after the client gave up), retried with backoff while the hub is unreachable.

export type LinkStatus = CamStatus | 'connecting' | 'unreachable';

// AgentCommand: commands for others' agents too (the hub sends them to the owner either way), so
// that the tab can draw what a SAR unit was told to fly. The tab's AgentLink does not subscribe on
// its own: this list holds every topic of LINK_TOPICS (AgentState, OwnershipChanged, AgentRemoved,
// ConvoyPlan).
export const SUBSCRIBED_TOPICS: TopicName[] = ['AgentAnnouncement', 'AgentState', 'AgentCommand', 'AgentRemoved', 'OwnershipChanged', 'NoFlyZone', 'SarOperation', 'ConvoyPlan', 'ConflictAdvisory', 'Vertiport', 'VertiportSlot'];

export interface LinkOptions {
  url: string;
  ownerId: string;
  name: string;
  /** Wires topic handlers onto a fresh client, before it subscribes. */
  attach(client: CamClient): void;
  onSnapshot(snapshot: WorldSnapshot): void;
  onStatus(status: LinkStatus, detail?: string): void;
}

const BACKOFF_MS = [500, 1000, 2000, 4000, 8000];

export class HubLink {
  client: CamClient | undefined;
  status: LinkStatus = 'connecting';
  private attempt = 0;
  private stopped = false;
  private timer: ReturnType<typeof setTimeout> | undefined;
  /** States come as compact frames of the region the camera looks at (`?region=off`: the whole world). */
  private readonly followView = typeof location === 'undefined' || new URLSearchParams(location.search).get('region') !== 'off';
  /**
   * MessagePack by default: compact frames arrive as binary (no base64 text to decode) and the rest
   * decodes cheaper than JSON on the main thread; `?protocol=json` speaks JSON.
   */
  private readonly protocol: 'json' | 'messagepack' = typeof location !== 'undefined' && new URLSearchParams(location.search).get('protocol') === 'json' ? 'json' : 'messagepack';
  private readonly region = new ViewRegion((r) => this.require().updateRegion(r));
  private lastView: { target: Vec; eye: Vec } | undefined;

  constructor(private readonly options: LinkOptions) {
    takeTokenFromUrl();
  }

  /** The camera moved (called every frame): the region follows it, debounced. */
  view(target: Vec, eye: Vec, nowMs: number): void {
    this.lastView = { target: { x: target.x, y: target.y, z: target.z }, eye: { x: eye.x, y: eye.y, z: eye.z } };
    if (this.followView && this.connected()) this.region.view(target, eye, nowMs);
  }

  start(): void {
    void this.connect();
  }

  private set(status: LinkStatus, detail?: string): void {
    this.status = status;
    this.options.onStatus(status, detail);
  }

  private async connect(): Promise<void> {
    if (this.stopped) return;
    this.set(this.attempt === 0 ? 'connecting' : 'unreachable', this.attempt === 0 ? undefined : 'retrying');
    let client: CamClient;
    try {
      // A factory: the official client asks it at every negotiate and transport connect.
      const accessToken = currentToken() ? () => currentToken() ?? '' : undefined;
      const { ownerId } = this.options;
      // The ownerToken is kept beside the id: a reload, a reconnect and a reclaim present it.
      const ownerToken = readOwnerToken(ownerId);
      client = await CamClient.connect({
        url: this.options.url,
        ownerId,
        ownerKind: 'tab',
        name: this.options.name,
        protocol: this.protocol,
        ...(ownerToken !== undefined ? { ownerToken } : {}),
        onOwnerToken: (token) => keepOwnerToken(ownerId, token),
        ...(accessToken ? { accessToken } : {}),
      });
    } catch (err) {
      const delay = BACKOFF_MS[Math.min(this.attempt, BACKOFF_MS.length - 1)];
      this.attempt++;
      this.set('unreachable', `${(err as Error).message}; retrying in ${Math.round(delay / 1000)} s`);
      this.timer = setTimeout(() => void this.connect(), delay);
      return;
    }
    this.attempt = 0;
    this.client = client;
    this.options.attach(client);
    client.onSnapshot((s) => this.options.onSnapshot(s));
    client.onStatus((s) => {
      if (this.client !== client) return;
      this.set(s);
      if (s === 'disconnected' && !this.stopped) {
        // The client gave up (or the hub closed us): start over with a new connection.
        this.client = undefined;
        this.timer = setTimeout(() => void this.connect(), 1000);
      }
    });
    try {
      const region = this.followView && this.lastView ? regionFor(this.lastView.target, this.lastView.eye) : undefined;
      this.region.reset(region);
      await client.subscribe({ topics: SUBSCRIBED_TOPICS, encoding: 'compact', ...(region ? { region } : {}) });
      this.set('connected');
    } catch (err) {
      this.set('unreachable', `subscribe failed: ${(err as Error).message}`);
      this.client = undefined;
      await client.close().catch(() => undefined);
      this.timer = setTimeout(() => void this.connect(), 2000);
    }
  }

  connected(): boolean {
    return this.status === 'connected' && this.client !== undefined;
  }

  /** The client, or a clear error when there is none right now. */
  require(): CamClient {
    if (!this.client || this.status !== 'connected') throw new Error(`not connected to the hub (${this.status})`);
    return this.client;
  }

  /**
   * Says goodbye: the hub is told this is a clean close (SignalR Close message), so it hands this
   * tab's agents over at once instead of waiting out the grace period for a lost connection.
   */
  async stop(): Promise<void> {
    this.stopped = true;
    clearTimeout(this.timer);
    const client = this.client;
    this.client = undefined;
    this.set('disconnected', 'closed by this tab');
    await client?.close();
  }

  /** Who the hub says this tab is, with its current token. */
  whoami(): Promise<WhoAmI> {
    return fetchWhoAmI(this.options.url, currentToken());
  }

  /** Keeps a new token (or forgets it for '') and connects again with it. */
  async useToken(token: string): Promise<void> {
    storeToken(token);
    if (this.stopped) return;
    await this.stop();
    this.restart();
  }

  /** Connects again after stop() (a page restored from the back-forward cache). */
  restart(): void {
    if (!this.stopped) return;
    this.stopped = false;
    this.attempt = 0;
    void this.connect();
  }
}
