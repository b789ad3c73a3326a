import * as THREE from 'three';
import type { App } from './app';
import { Fleet, type FleetLike } from './scene/fleet';
import { FullFleet } from './scene/fullFleet';
import { NaiveFleet } from './scene/naiveFleet';
import { Labels, type LabelSpec } from './scene/labels';
import { Overlays } from './scene/overlays';
import { ConflictLines } from './conflicts/conflictLines';
import { WeatherOverlay } from './weather/weatherOverlay';
import { Trails } from './scene/trails';
import { createStage, pixelsPer100m, type Stage, type StageOptions } from './scene/view';
import { StaticLayer, type CopyMode, type StaticPath } from './scene/staticLayer';
import type { AgentStore } from './store';
import type { WorldState } from './worldEvents';

/** What a frame draws: the live App, or a recording's player. */
export interface FrameSource {
  readonly store: AgentStore;
  readonly world: WorldState;
  tick(nowMs: number): void;
}

// The render loop: takes in the store's changes, rewrites the instances of agents that moved
// (scene/fleet.ts), trails of the live ones, labels of the selected and hovered ones, then draws.
// The scene update is timed on its own (performance.now()) so that its cost can be told apart from
// the GPU's, which under software rendering dominates the frame.

export interface RenderStats {
  fps: number;
  agentsDrawn: number;
  /** Of which live: a state within the store's stale time (the others are drawn dimmed at their last pose). */
  agentsLive: number;
  /** Of the live ones, drawn with their full model (the others, drawn small, with the far model). */
  agentsFull: number;
  drawCalls: number;
  /** Main-thread milliseconds spent updating the scene in the last frame, and the median of the last 120. */
  updateMs: number;
  updateMedianMs: number;
  /** Main-thread ms of the last renderer.render() call (command submission; the GPU works elsewhere). */
  renderMs: number;
  frames: number;
}

function median(values: number[]): number {
  if (values.length === 0) return 0;
  const s = [...values].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
}

export class Renderer {
  readonly stage: Stage;
  /** Draws the static stage once per camera pose and reuses it while the camera is still. */
  readonly staticLayer: StaticLayer;
  readonly fleet: FleetLike;
  /** What is drawn over the static layer every frame (layer 0): fleet, trails, overlays, conflict lines, weather. */
  private readonly dynamic: THREE.Object3D[];
  readonly trails = new Trails();
  readonly overlays: Overlays;
  readonly conflictLines = new ConflictLines();
  readonly weather: WeatherOverlay;
  private readonly labels: Labels;
  readonly selected = new Set<string>();
  hovered: string | undefined;
  labelsEnabled = true;
  private frameTimes: number[] = [];
  private updateTimes: number[] = [];
  private worldVersion = -1;
  readonly stats: RenderStats = { fps: 0, agentsDrawn: 0, agentsLive: 0, agentsFull: 0, drawCalls: 0, updateMs: 0, updateMedianMs: 0, renderMs: 0, frames: 0 };
  private running = false;
  private readonly scaleBar: HTMLElement | null;
  private readonly scaleText: HTMLElement | null;
  private source: FrameSource;
  /** Keeps membership numbers of different sources apart, so the fleet re-sorts on a switch. */
  private sourceBase = 0;

  constructor(
    canvas: HTMLCanvasElement,
    labelRoot: HTMLElement,
    private readonly app: App,
    options: StageOptions & { fleet?: 'naive' | 'full'; lod?: boolean; staticCache?: boolean; staticCopy?: CopyMode } = {},
  ) {
    this.stage = createStage(canvas, options);
    this.staticLayer = new StaticLayer(this.stage.renderer, this.stage.scene, this.stage.camera);
    if (options.staticCache === false) this.staticLayer.setEnabled(false);
    if (options.staticCopy) this.staticLayer.copyMode = options.staticCopy;
    this.fleet = options.fleet === 'naive' ? new NaiveFleet() : options.fleet === 'full' ? new FullFleet() : new Fleet();
    if (this.fleet instanceof Fleet && options.lod === false) this.fleet.lod = false;
    this.overlays = new Overlays(app.toEnu);
    this.labels = new Labels(labelRoot);
    this.weather = new WeatherOverlay(app.toEnu);
    this.dynamic = [this.fleet.group, this.trails.lines, this.overlays.group, this.conflictLines.lines, this.weather.group];
    this.stage.scene.add(...this.dynamic);
    this.scaleBar = document.querySelector('#scalebar .bar');
    this.scaleText = document.querySelector('#scalebar span');
    this.source = app;
  }

  /** Draws another source (a recording) instead of the live world; null: the live world again. */
  setSource(source: FrameSource | null): void {
    this.source = source ?? this.app;
    this.sourceBase += 1e9;
    this.worldVersion = -1;
    this.selected.clear();
    this.hovered = undefined;
  }

  get drawing(): FrameSource {
    return this.source;
  }

  /** Called after every frame with its scene-update time (ms): profiling. */
  readonly frameListeners = new Set<(updateMs: number, now: number) => void>();
  /** Called at the start of every drawn frame, before the orbit controls update (camera moves). */
  readonly beforeFrame = new Set<(now: number) => void>();
  /** Frames per second at most (0: as fast as the display refreshes). */
  maxFps = 0;

  start(): void {
    if (this.running) return;
    this.running = true;
    let last = 0;
    let cost = 0;
    const loop = () => {
      if (!this.running) return;
      const now = performance.now();
      this.app.drawAges.presented(this.app.hubNow());
      // A frame cap (maxFps) leaves CPU to other tabs; and when a frame held the main thread long
      // (WebGL on the CPU of a busy machine: uploads and command submission) at least as much time
      // again is left free after it, so that messages, the simulation's hand-offs and the panels are
      // never starved by drawing. The time is the frame's own, not the wait for the next animation
      // frame: while the GPU (or SwiftShader, in its own process) works, this thread is free.
      const gap = Math.max(this.maxFps > 0 ? 1000 / this.maxFps - 2 : 0, cost > 50 ? 2 * cost : 0);
      if (now - last >= gap) {
        last = now;
        this.frame(now);
        cost = performance.now() - now;
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  stop(): void {
    this.running = false;
  }

  private syncWorld(): void {
    const w = this.source.world;
    if (w.version === this.worldVersion) return;
    this.worldVersion = w.version;
    this.overlays.clear();
    for (const z of w.zones.values()) this.overlays.setZone(z);
    for (const o of w.operations.values()) this.overlays.setOperation(o);
    for (const p of w.convoys.values()) this.overlays.setConvoy(p);
    this.weather.setZones(w.zones.values());
  }

  /** Takes in what changed, rewrites the instances, trails and labels that need it; returns the milliseconds it took. */
  updateScene(now: number): number {
    const t0 = performance.now();
    const { camera } = this.stage;
    const { width, height } = this.stage.size; // cached: reading the layout here would force it
    const store = this.source.store;
    this.fleet.sync(store, store.membership + this.sourceBase);
    this.fleet.update(now, camera, height, this.selected, this.hovered);
    this.trails.update(now, (fn) => this.fleet.forEachLive(fn), this.fleet.liveCount(), { eye: camera.position, always: this.selected });
    this.updateConflictsAndWeather(now);
    const specs: LabelSpec[] = [];
    if (this.labelsEnabled && this.selected.size + (this.hovered ? 1 : 0) <= 50) {
      for (const id of this.selected) this.labelSpec(id, store, specs);
      if (this.hovered && !this.selected.has(this.hovered)) this.labelSpec(this.hovered, store, specs);
    }
    this.labels.update(specs, camera, width, height);
    // World matrices are part of the update (a Mesh per agent pays here); render() then skips them.
    this.stage.scene.updateMatrixWorld();
    return performance.now() - t0;
  }

  private readonly at: [number, number, number] = [0, 0, 0];

  private labelSpec(id: string, store: AgentStore, specs: LabelSpec[]): void {
    const r = store.get(id);
    if (!r || !this.fleet.positionOf(id, this.at)) return;
    const [x, y, z] = this.at;
    const v = r.state.velocity;
    const speed = Math.hypot(v[0], v[1], v[2]);
    const owner = r.owned ? 'this tab' : r.ownerId;
    specs.push({ id: r.id, x, y, z, text: `${r.name} · ${r.type} · ${owner} · ${r.mode} · ${speed.toFixed(1)} m/s · ${Math.round(z)} m` });
  }

  /** Conflict lines between the vehicles where they are drawn; wind arrows and moving cells. */
  private updateConflictsAndWeather(now: number): void {
    const advisory = this.app.advisories.current(now);
    const at = new Map<string, [number, number, number]>();
    for (const c of advisory?.conflicts ?? []) {
      for (const id of [c.a, c.b]) {
        const p: [number, number, number] = [0, 0, 0];
        if (!at.has(id) && this.fleet.positionOf(id, p)) at.set(id, p);
      }
    }
    this.conflictLines.update(advisory, (id) => at.get(id));
    this.weather.setWind(this.app.worldDescription.wind);
    this.weather.update(this.app.hubNow(), now);
  }

  private frame(now: number): void {
    const { camera, controls } = this.stage;
    this.app.tick(now);
    if (this.source !== this.app) this.source.tick(now);
    this.syncWorld();
    for (const l of this.beforeFrame) l(now);
    controls.update();
    this.app.link.view(controls.target, camera.position, now);
    const ms = this.updateScene(now);
    const r0 = performance.now();
    this.staticLayer.draw();
    this.stats.renderMs = performance.now() - r0;
    if (this.source === this.app) this.app.drawAges.renderCalled();

    this.stats.frames++;
    this.stats.updateMs = ms;
    this.updateTimes.push(ms);
    if (this.updateTimes.length > 120) this.updateTimes.shift();
    this.frameTimes.push(now);
    while (this.frameTimes.length > 0 && now - this.frameTimes[0] > 1000) this.frameTimes.shift();
    this.stats.fps = this.frameTimes.length;
    this.stats.agentsDrawn = this.fleet.drawnCount();
    this.stats.agentsLive = this.fleet.liveCount();
    this.stats.agentsFull = this.fleet.fullCount();
    this.stats.drawCalls = this.staticLayer.drawCalls;
    if (this.stats.frames % 30 === 0) this.stats.updateMedianMs = median(this.updateTimes);
    this.updateScaleBar(controls.target);
    for (const l of this.frameListeners) l(ms, now);
  }

  /**
   * Benchmarks: draws the scene as it is `frames` times back to back, each draw followed by a
   * 1-pixel readPixels (which waits for the GPU, or SwiftShader, to finish it); ms per frame.
   * `path` forces how: directly, from the cache, or rebuilding the cache every time.
   */
  timeDraw(frames: number, path: StaticPath): number[] {
    const gl = this.stage.renderer.getContext();
    const pixel = new Uint8Array(4);
    const out: number[] = [];
    for (let i = 0; i < frames; i++) {
      const t0 = performance.now();
      this.staticLayer.draw(path);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
      out.push(performance.now() - t0);
    }
    return out;
  }

  /**
   * Benchmarks: where a cached frame's drawing time goes. Draws it `rounds` times in each of four
   * forms, interleaved (so drifting load hits each alike): everything, without the trails, without
   * the trails and the fleet, and the static layer alone (no dynamic object); median ms per frame of each.
   */
  timeParts(rounds: number): { all: number; withoutTrails: number; withoutFleet: number; staticOnly: number } {
    const forms: THREE.Object3D[][] = [[], [this.trails.lines], [this.trails.lines, this.fleet.group], this.dynamic];
    const times: number[][] = forms.map(() => []);
    for (let r = 0; r < rounds; r++) {
      forms.forEach((hidden, f) => {
        const was = hidden.map((o) => o.visible);
        for (const o of hidden) o.visible = false;
        times[f].push(this.timeDraw(1, 'cached')[0]);
        hidden.forEach((o, i) => (o.visible = was[i]));
      });
    }
    const [all, withoutTrails, withoutFleet, staticOnly] = times.map(median);
    return { all, withoutTrails, withoutFleet, staticOnly };
  }

  private updateScaleBar(target: THREE.Vector3): void {
    if (!this.scaleBar || !this.scaleText) return;
    const h = this.stage.size.height;
    let px = pixelsPer100m(this.stage.camera, target, h);
    let metres = 100;
    // Keep the bar between 60 and 200 pixels: 10 m, 100 m, 1 km...
    while (px < 60 && metres < 100_000) {
      px *= 10;
      metres *= 10;
    }
    while (px > 200 && metres > 1) {
      px /= 10;
      metres /= 10;
    }
    this.scaleBar.style.width = `${px.toFixed(0)}px`;
    this.scaleText.textContent = metres >= 1000 ? `${metres / 1000} km` : `${metres} m`;
  }
}
