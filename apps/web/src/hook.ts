import * as THREE from 'three';
import type { Command, ConflictAdvisory, ConvoyPlan, FlightMode, NoFlyZone, SarOperation, VehicleType } from '@cam/protocol';
import type { DrawnConflict } from './conflicts/conflictLines';
import type { DrawnCell } from './weather/weatherOverlay';
import type { App } from './app';
import type { Renderer } from './render';
import { Fleet } from './scene/fleet';
import { announceSar, endSar, searchTracks, type SarRequest, type SearchTrack } from './sar';
import type { WorldEvent } from './worldEvents';
import type { ReplayController } from './replay/controller';
import type { MetricsPanel } from './ui/metricsPanel';
import type { CockpitHook } from './cockpit/cockpit';
import type { ConvoyHook } from './convoy-panel/hook';
import type { ScenarioHook } from './scenario-panel/hook';

/** Members added by the cockpit and the panels' own modules. */
export type CamExtras = CockpitHook & ConvoyHook & ScenarioHook;

/** Driving a recording opened in the tab (see README.md). */
export interface CamReplayHook {
  /** Opens a recording (MCAP bytes or a URL); the tab stops publishing until close(). */
  open(source: Uint8Array | ArrayBuffer | string): Promise<void>;
  close(): void;
  isOpen(): boolean;
  seek(t: number): void;
  play(): void;
  pause(): void;
  speed(x?: number): number;
  /** Seconds since the recording's first message. */
  time(): number;
  duration(): number;
  /** Absolute log time of the recording's first message, seconds (sim time for headless runs). */
  start(): number;
  /** Agents at the current time, as drawn: positions interpolated between the recorded states. */
  agents(): { id: string; type: string; name: string; position: [number, number, number]; velocity: [number, number, number]; mode: string }[];
  /** The recording's report attachment, if any. */
  report(): unknown;
  /** How many SAR unit search tracks the replay draws now. */
  searchTracks(): number;
}

// window.__cam: the test and scripting hook (a public contract; see README.md).

export interface CamAgentInfo {
  id: string;
  type: VehicleType;
  name: string;
  ownerId: string;
  ownerKind: string;
  owned: boolean;
  position: [number, number, number];
  velocity: [number, number, number];
  mode: FlightMode;
  /** A state came in the last few seconds (false: outside the region this tab asks states for, or the hub away; drawn as a dimmed marker). */
  live: boolean;
}

/** The rest of the hook comes from the cockpit and the panels that add to it (see README.md). */
export interface CamHook extends CockpitHook, ConvoyHook, ScenarioHook {
  connected(): boolean;
  agents(): CamAgentInfo[];
  spawn(req: { type: VehicleType; position?: [number, number, number]; name?: string }): Promise<string>;
  command(agentId: string, command: Command): Promise<void>;
  /** `agentsLive`: of the agents drawn, those with a state in the last few seconds (the others are drawn dimmed at their last pose). */
  stats(): { fps: number; agentsDrawn: number; agentsLive: number; agentsFull: number; drawCalls: number; updateMs: number; updateMedianMs: number; frames: number };
  /** Level of detail of live agents (far ones drawn with a low-poly model): sets it when given (false: every live agent with its full model, the benchmarks' baseline); returns whether it is on. */
  lod(on?: boolean): boolean;
  /**
   * The static-layer cache (sky, terrain, city, ballpark, grid drawn once per still camera pose): sets
   * it when given (false: every frame drawn directly, the benchmarks' baseline, as `?static=direct`);
   * returns whether it is on, how the last frame was drawn, how often the cache was drawn, the frames
   * drawn so far and how the cache is put back (`copy`: one blitFramebuffer, or a full-screen triangle).
   */
  staticCache(on?: boolean): { on: boolean; path: 'direct' | 'cached' | 'rebuilt'; rebuilds: number; frames: number; copy: 'blit' | 'triangle' };
  /**
   * Benchmarks: draws the scene as it stands `frames` times back to back, each followed by a
   * 1-pixel readPixels (waits for the rasteriser); `path` forces the way (default 'direct');
   * returns ms per frame.
   */
  timeDraw(frames: number, path?: 'direct' | 'cached' | 'rebuilt'): number[];
  /**
   * Benchmarks: median ms of a cached frame drawn alone (as timeDraw) over `rounds` (1 to 200) of four
   * forms interleaved: everything, without the trails, without the trails and the fleet, the static layer alone.
   */
  timeParts(rounds: number): { all: number; withoutTrails: number; withoutFleet: number; staticOnly: number };
  /** Compact state frames received since the page loaded: count, states, main-thread ms spent applying them to the store. */
  stateFrames(): { frames: number; states: number; applyMs: number };
  ownerId(): string;
  status(): string;
  remove(agentId: string): Promise<void>;
  zones(): NoFlyZone[];
  operations(): SarOperation[];
  convoys(): ConvoyPlan[];
  events(): WorldEvent[];
  select(ids: string[]): void;
  selected(): string[];
  /** Where an agent is drawn on screen, CSS pixels from the canvas's top left; undefined if off screen. */
  screenPosition(agentId: string): [number, number] | undefined;
  /** Moves the camera (ENU metres). */
  view(position: [number, number, number], target: [number, number, number]): void;
  /**
   * Benchmarks: records every frame for `durationMs`, then reports frame rate and scene-update times,
   * and publish-to-draw (`drawAge*`: how old, on the hub clock, each remote state taken in was when the
   * first frame showing it reached the display; `receiptAge*` the same at receipt; `drawAgeDropped`
   * counts states beyond its bounds).
   */
  profile(durationMs: number): Promise<{ frames: number; fps: number; intervalP50Ms: number; intervalP99Ms: number; updateMedianMs: number; updateP95Ms: number; renderMedianMs: number; drawCalls: number; agentsDrawn: number; agentsLive: number; agentsFull: number; drawAgeP50Ms: number; drawAgeP99Ms: number; receiptAgeP50Ms: number; receiptAgeP99Ms: number; drawAgeStates: number; drawAgeDropped: number }>;
  /**
   * Benchmarks: runs the scene update alone (no drawing) in `batches` batches of 10 calls, one
   * simulated frame apart; returns ms per call, one value per batch. Synthetic agents
   * (injectRemote) are fed at 10 Hz of the simulated time between calls, outside the timing.
   */
  timeUpdates(batches: number): number[];
  /**
   * Benchmarks: adds `count` synthetic remote agents, fed at 10 Hz without a hub. `live` of them
   * (default all) circle the ballpark; the others are announced only, spread over a 20 x 20 km
   * world, as agents outside the region the tab asks states for.
   */
  injectRemote(count: number, options?: { live?: number }): void;
  /**
   * Announces a SAR operation over a circle (centre `{lat, lon}` or ENU `position` [east, north]),
   * `radius` metres, a window of `minutes` from now; resolves to its id once the hub accepted it.
   */
  announceSar(req: SarRequest): Promise<string>;
  /** Ends a SAR operation as its operator (published with status 'ended'). */
  endSar(id: string): Promise<void>;
  /** The search tracks drawn: each active operation's unit and its commanded waypoints (ENU). */
  searchTracks(): SearchTrack[];
  /** Where an ENU point is drawn, CSS pixels from the canvas's top left; undefined if off screen. */
  project(position: [number, number, number]): [number, number] | undefined;
  /** Geodetic point to ENU metres around the world origin (`alt` defaults to the origin's). */
  toEnu(point: { lat: number; lon: number; alt?: number }): [number, number, number];
  /** What the scene draws now: ids of zone, SAR area and convoy overlays, and the number of unit search tracks. */
  drawn(): {
    zones: string[];
    operations: string[];
    convoys: { id: string; routePoints: number; nominalPoints: number }[];
    searchTracks: number;
    /** A line per conflicting pair of the latest advisory whose vehicles are drawn. */
    conflictLines: DrawnConflict[];
    /** Moving hazard cells drawn now (zones that carry a `cell`), ENU centre. */
    cells: DrawnCell[];
    /** Wind arrows drawn (0 in still air). */
    windArrows: number;
  };
  /** The conflict service's latest advisory, if one arrived in the last 5 s. */
  conflicts(): ConflictAdvisory | undefined;
  replay: CamReplayHook;
  /** What the metrics panel plots now: per series key (`cohesion:<convoy>`...) [seconds, values]; `hub` says why rates are missing ('' when read). */
  metrics(): { source: 'live' | 'replay'; hub: string; series: Record<string, [number[], number[]]> };
}

declare global {
  interface Window {
    __cam: CamHook;
  }
}

const v = new THREE.Vector3();

/** The q-quantile (nearest rank) of some values; NaN for none. */
function quantile(values: readonly number[], q: number): number {
  return sortedQuantile([...values].sort((a, b) => a - b), q);
}

/** The same of values already sorted ascending. */
function sortedQuantile(s: ArrayLike<number>, q: number): number {
  if (s.length === 0) return NaN;
  return s[Math.min(s.length - 1, Math.max(0, Math.ceil(q * s.length) - 1))];
}

/** Feeds of the synthetic agents: called with a local time (ms), they publish the states due by then. */
const syntheticFeeds: ((nowMs: number) => void)[] = [];

function injectRemote(app: App, count: number, live = count): void {
  if (!Number.isInteger(count) || count < 0) throw new Error(`injectRemote: count: must be a whole number >= 0, got ${count}`);
  if (!Number.isInteger(live) || live < 0 || live > count) throw new Error(`injectRemote: live: must be a whole number from 0 to count (${count}), got ${live}`);
  const t0 = performance.now();
  const ids: string[] = [];
  const base = app.store.size;
  let seed = 0x2545f491 ^ base;
  const random = () => ((seed = (Math.imul(seed, 1664525) + 1013904223) >>> 0) / 2 ** 32);
  for (let i = 0; i < count; i++) {
    const id = `synthetic.${base + i}`;
    if (i < live) ids.push(id);
    const type: VehicleType = i % 3 === 0 ? 'vtol' : 'quadrotor';
    const position: [number, number, number] = i < live ? [0, 0, 100] : [(random() * 2 - 1) * 10_000, (random() * 2 - 1) * 10_000, 40 + random() * 400];
    const state = { id, seq: 0, t: 0, position, velocity: [0, 0, 0] as [number, number, number], attitude: [0, 0, random() * 6.28] as [number, number, number], mode: 'waypoint' as FlightMode };
    app.store.announce({ id, type, ownerId: 'synthetic', ownerKind: 'external', name: `Synthetic ${base + i}`, state }, 1, t0).local = true;
  }
  let seq = 0;
  let fedUntil = -Infinity;
  const feed = (now: number) => {
    if (now - fedUntil < 100) return;
    fedUntil = now;
    const t = (now - t0) / 1000;
    seq++;
    ids.forEach((id, i) => {
      const r = 150 + (i % 50) * 30;
      const w = (i % 2 ? 1 : -1) * (12 / r); // 12 m/s along the circle
      const phase = (i * 2.399) % (Math.PI * 2);
      const a = phase + w * t;
      const z = 40 + (i % 17) * 12;
      app.store.applyState(
        { id, seq, t, position: [r * Math.cos(a), r * Math.sin(a), z], velocity: [-r * w * Math.sin(a), r * w * Math.cos(a), 0], attitude: [0, 0, a + (w > 0 ? Math.PI / 2 : -Math.PI / 2)], mode: 'waypoint' },
        now,
      );
    });
  };
  syntheticFeeds.push(feed);
  feed(t0);
  setInterval(() => feed(performance.now()), 100);
}

function replayHook(replay: ReplayController): CamReplayHook {
  return {
    open: (source) => replay.open(source),
    close: () => replay.close(),
    isOpen: () => replay.player !== null,
    seek: (t) => replay.require().seek(t),
    play: () => replay.require().play(),
    pause: () => replay.require().pause(),
    speed: (x) => {
      const p = replay.require();
      if (x !== undefined) p.setSpeed(x);
      return p.speed;
    },
    time: () => replay.require().time,
    duration: () => replay.require().duration,
    start: () => Number(replay.require().recording.startNs) / 1e9,
    agents: () => replay.require().agents(),
    report: () => replay.require().recording.report,
    searchTracks: () => replay.tracks?.count ?? 0,
  };
}

export function installHook(app: App, renderer: Renderer, replay: ReplayController, metrics: MetricsPanel, extra: CamExtras): void {
  const hook: CamHook = {
    ...extra,
    replay: replayHook(replay),
    metrics: () => {
      metrics.refresh();
      return metrics.plotted();
    },
    connected: () => app.link.connected(),
    agents: () => {
      const now = performance.now();
      return [...app.store.all()].map((r) => {
        const s = r.track.latest();
        return {
          id: r.id,
          type: r.type,
          name: r.name,
          ownerId: r.ownerId,
          ownerKind: r.ownerKind,
          owned: r.owned,
          position: s ? [s.p[0], s.p[1], s.p[2]] : [...r.state.position],
          velocity: s ? [s.v[0], s.v[1], s.v[2]] : [...r.state.velocity],
          mode: r.mode,
          live: now - r.receivedAt <= app.store.staleAfterMs,
        };
      });
    },
    spawn: (req) => app.spawn(req),
    command: (agentId, command) => app.command(agentId, command),
    stats: () => {
      const s = renderer.stats;
      return { fps: s.fps, agentsDrawn: s.agentsDrawn, agentsLive: s.agentsLive, agentsFull: s.agentsFull, drawCalls: s.drawCalls, updateMs: s.updateMs, updateMedianMs: s.updateMedianMs, frames: s.frames };
    },
    lod: (on) => {
      const fleet = renderer.fleet;
      if (!(fleet instanceof Fleet)) return false; // the baselines draw every agent with its full model
      if (on !== undefined) {
        if (typeof on !== 'boolean') throw new Error(`lod: on: must be true or false, got ${String(on)}`);
        fleet.lod = on;
      }
      return fleet.lod;
    },
    staticCache: (on) => {
      const layer = renderer.staticLayer;
      if (on !== undefined) {
        if (typeof on !== 'boolean') throw new Error(`staticCache: on: must be true or false, got ${String(on)}`);
        layer.setEnabled(on);
      }
      return { on: layer.enabled, path: layer.path, rebuilds: layer.rebuilds, frames: renderer.stats.frames, copy: layer.copyMode };
    },
    timeDraw: (frames, path = 'direct') => {
      if (!Number.isInteger(frames) || frames < 1 || frames > 1000) throw new Error(`timeDraw: frames: must be a whole number from 1 to 1000, got ${String(frames)}`);
      if (path !== 'direct' && path !== 'cached' && path !== 'rebuilt') throw new Error(`timeDraw: path: must be 'direct', 'cached' or 'rebuilt', got ${String(path)}`);
      return renderer.timeDraw(frames, path);
    },
    timeParts: (rounds) => {
      if (!Number.isInteger(rounds) || rounds < 1 || rounds > 200) throw new Error(`timeParts: rounds: must be a whole number from 1 to 200, got ${String(rounds)}`);
      return renderer.timeParts(rounds);
    },
    stateFrames: () => ({ ...app.stateFrames }),
    ownerId: () => app.ownerId,
    status: () => app.link.status,
    remove: (agentId) => app.remove(agentId),
    zones: () => [...app.world.zones.values()],
    operations: () => [...app.world.operations.values()],
    convoys: () => [...app.world.convoys.values()],
    events: () => [...app.events.items],
    select: (ids) => {
      renderer.selected.clear();
      for (const id of ids) renderer.selected.add(id);
    },
    selected: () => [...renderer.selected],
    screenPosition: (agentId) => {
      const canvas = renderer.stage.renderer.domElement;
      const at: [number, number, number] = [0, 0, 0];
      if (!renderer.fleet.positionOf(agentId, at)) return undefined;
      v.set(...at).project(renderer.stage.camera);
      if (Math.abs(v.x) <= 1 && Math.abs(v.y) <= 1 && v.z <= 1) return [((v.x + 1) / 2) * canvas.clientWidth, ((1 - v.y) / 2) * canvas.clientHeight];
      return undefined;
    },
    view: (position, target) => {
      const { camera, controls } = renderer.stage;
      camera.position.set(...position);
      controls.target.set(...target);
      controls.update();
      camera.updateMatrixWorld(); // so that project() and screenPosition() see the new view before the next frame
    },
    injectRemote: (count, options) => injectRemote(app, count, options?.live ?? count),
    announceSar: (req) => announceSar(app, req),
    endSar: (id) => endSar(app, id),
    searchTracks: () => searchTracks(app).map((t) => ({ ...t, waypoints: t.waypoints.map((p) => [p[0], p[1], p[2]]) })),
    project: (position) => {
      const canvas = renderer.stage.renderer.domElement;
      renderer.stage.camera.updateMatrixWorld();
      v.set(position[0], position[1], position[2]).project(renderer.stage.camera);
      if (Math.abs(v.x) > 1 || Math.abs(v.y) > 1 || v.z > 1) return undefined;
      return [((v.x + 1) / 2) * canvas.clientWidth, ((1 - v.y) / 2) * canvas.clientHeight];
    },
    toEnu: (point) => app.toEnu(point),
    drawn: () => {
      const o = renderer.overlays;
      const tracks = renderer.stage.scene.getObjectByName('sar-search-tracks');
      return {
        zones: o.zoneList().map((z) => z.id),
        operations: o.operationList().map((op) => op.id),
        convoys: o.convoyList().map((c) => ({ id: c.id, routePoints: c.route.length, nominalPoints: c.nominalRoute.length })),
        searchTracks: tracks ? tracks.children.filter((c) => c.name.startsWith('track-')).length : 0,
        conflictLines: renderer.conflictLines.drawnList.map((c) => ({ ...c })),
        cells: renderer.weather.drawnCells.map((c) => ({ ...c, center: [c.center[0], c.center[1]] as [number, number] })),
        windArrows: renderer.weather.arrowCount(),
      };
    },
    conflicts: () => app.advisories.current(performance.now()),
    timeUpdates: (batches) => {
      const out: number[] = [];
      let now = performance.now();
      for (let b = 0; b < batches; b++) {
        let ms = 0;
        for (let i = 0; i < 10; i++) {
          now += 1000 / 60;
          for (const feed of syntheticFeeds) feed(now); // the states a real tab would have taken in by then
          const t0 = performance.now();
          renderer.updateScene(now);
          ms += performance.now() - t0;
        }
        out.push(ms / 10);
      }
      return out;
    },
    profile: (durationMs) =>
      new Promise((resolve) => {
        const times: number[] = [];
        const renders: number[] = [];
        const intervals: number[] = [];
        let first = 0;
        let last = 0;
        const listener = (ms: number, now: number) => {
          if (times.length === 0) first = now;
          else intervals.push(now - last);
          last = now;
          times.push(ms);
          renders.push(renderer.stats.renderMs);
        };
        renderer.frameListeners.add(listener);
        app.drawAges.arm();
        setTimeout(() => {
          renderer.frameListeners.delete(listener);
          const dropped = app.drawAges.dropped;
          const recorded = app.drawAges.disarm();
          const ages = recorded.drawn.sort();
          const receipts = recorded.received.sort();
          const sorted = [...times].sort((a, b) => a - b);
          const q = (f: number) => (sorted.length ? sorted[Math.min(sorted.length - 1, Math.floor(f * sorted.length))] : 0);
          const med = (values: number[]) => {
            const v = [...values].sort((a, b) => a - b);
            const m = v.length >> 1;
            return v.length === 0 ? 0 : v.length % 2 ? v[m] : (v[m - 1] + v[m]) / 2;
          };
          const median = med(times);
          resolve({
            frames: times.length,
            fps: times.length > 1 ? ((times.length - 1) * 1000) / (last - first) : 0,
            // Between drawn frames (the loop skips animation frames while a slow one's time is left free).
            intervalP50Ms: quantile(intervals, 0.5),
            intervalP99Ms: quantile(intervals, 0.99),
            updateMedianMs: median,
            updateP95Ms: q(0.95),
            renderMedianMs: med(renders),
            drawCalls: renderer.stats.drawCalls,
            agentsDrawn: renderer.stats.agentsDrawn,
            agentsLive: renderer.stats.agentsLive,
            agentsFull: renderer.stats.agentsFull,
            // Publish-to-draw of the remote states taken in during the window (drawAge.ts).
            drawAgeP50Ms: sortedQuantile(ages, 0.5),
            drawAgeP99Ms: sortedQuantile(ages, 0.99),
            receiptAgeP50Ms: sortedQuantile(receipts, 0.5),
            receiptAgeP99Ms: sortedQuantile(receipts, 0.99),
            drawAgeStates: ages.length,
            drawAgeDropped: dropped,
          });
        }, durationMs);
      }),
  };
  window.__cam = hook;
}
