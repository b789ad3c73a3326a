import { enuToGeodetic } from '@cam/sim';
import type { App } from '../app';
import type { Renderer } from '../render';
import type { ReplayController } from '../replay/controller';
import { CameraRig } from './camera';
import { makeCollapsible } from './collapse';
import { CommandPath } from './commandPath';
import { GroundTools } from './groundTool';
import { Help } from './help';
import { Hud } from './hud';
import { inspect, type Inspection } from './inspect';
import { InspectorPanel } from './inspectorPanel';
import { installKeys } from './keys';
import { Measure } from './measure';
import { StateAges } from './stateAges';

// The cockpit: camera moves, the inspector, the time and cursor bar, the distance tool, help and
// keys, collapsible panels. It reads the renderer's drawing source (live world or a recording)
// and moves the camera before the orbit controls update on each frame.

export interface CockpitHook {
  follow(agentId: string | null): void;
  following(): string | undefined;
  frame(ids?: string[]): boolean;
  topView(on?: boolean): boolean;
  resetView(): void;
  cameraMoving(): boolean;
  inspect(agentId?: string): Inspection | undefined;
  cursor(): { enu: [number, number]; lat: number; lon: number } | undefined;
  measure(a: [number, number], b: [number, number]): number;
  hubTime(): number;
  help(on?: boolean): boolean;
  /** How many waypoints of the inspected agent's active command are drawn. */
  drawnCommand(): number;
}

export class Cockpit {
  readonly camera: CameraRig;
  readonly tools: GroundTools;
  readonly measureTool: Measure;
  private readonly path = new CommandPath();
  private readonly ages = new StateAges();
  private readonly inspector: InspectorPanel;
  private readonly hud: Hud;
  private readonly help = new Help();
  private cursorAt: { enu: [number, number]; lat: number; lon: number } | undefined;

  constructor(
    private readonly app: App,
    private readonly renderer: Renderer,
    private readonly replay: ReplayController,
    canvas: HTMLCanvasElement,
    panelsRoot: HTMLElement,
  ) {
    this.camera = new CameraRig(renderer);
    this.tools = new GroundTools(canvas, renderer);
    this.measureTool = new Measure(this.tools);
    renderer.stage.scene.add(this.path.group, this.measureTool.group);
    const actions = {
      follow: () => this.toggleFollow(),
      frame: () => this.frameSelection(),
      top: () => this.camera.setTop(),
      reset: () => this.camera.reset(),
      measure: () => this.measureTool.toggle(),
      help: () => this.help.show(),
    };
    this.hud = new Hud(actions);
    this.inspector = new InspectorPanel(actions);
    // The inspector sits right below the first panel (connection), above spawn and command.
    panelsRoot.insertBefore(this.inspector.section, panelsRoot.children[1] ?? null);
    makeCollapsible(panelsRoot);
    installKeys({ ...actions, inspector: () => this.inspector.focus(), filter: () => (document.querySelector('[data-testid=agent-filter]') as HTMLInputElement | null)?.focus(), helpVisible: () => this.help.visible(), closeHelp: () => this.help.show(false) });
    this.measureTool.onChange(() => this.hud.setDistance(this.measureTool.result?.metres, this.measureTool.active()));
    this.camera.onChange(() => this.hud.setState(this.camera.following !== undefined, this.camera.top));
    canvas.addEventListener('pointermove', (e) => this.setCursor(this.tools.ground(e.offsetX, e.offsetY)));
    canvas.addEventListener('pointerleave', () => this.setCursor(undefined));
    renderer.beforeFrame.add((now) => this.beforeFrame(now));
    setInterval(() => this.refresh(), 250);
  }

  private setCursor(p: [number, number] | undefined): void {
    if (!p) this.cursorAt = undefined;
    else {
      const g = enuToGeodetic([p[0], p[1], 0], this.app.worldDescription.origin);
      this.cursorAt = { enu: p, lat: g.lat, lon: g.lon };
    }
    this.hud.setCursor(this.cursorAt?.enu, this.cursorAt);
  }

  private single(): string | undefined {
    return this.renderer.selected.size === 1 ? [...this.renderer.selected][0] : undefined;
  }

  toggleFollow(): void {
    if (this.camera.following) return this.camera.follow(undefined);
    const id = this.single() ?? [...this.renderer.selected][0];
    if (id) this.camera.follow(id);
  }

  frameSelection(): boolean {
    return this.camera.frame([...this.renderer.selected]);
  }

  inspect(id = this.single()): Inspection | undefined {
    if (!id) return undefined;
    const source = this.renderer.drawing;
    const record = source.store.get(id);
    if (!record) return undefined;
    const now = performance.now();
    this.ages.watch(id, now);
    this.ages.tick(source.store, now);
    return inspect(record, source.store, source.world.convoys.values(), this.app.worldDescription.origin, this.ages.age(id, now));
  }

  private beforeFrame(now: number): void {
    this.camera.update(now);
    const id = this.single();
    if (id) this.ages.watch(id, now);
    this.ages.tick(this.renderer.drawing.store, now);
    const r = id ? this.renderer.drawing.store.get(id) : undefined;
    const c = r?.command;
    this.path.set(r ? [...r.state.position] : undefined, c?.kind === 'waypoints' ? c.waypoints : undefined);
  }

  private refresh(): void {
    const player = this.replay.player;
    this.hud.setClock(this.app.hubNow(), player ? { time: player.time, duration: player.duration, logStart: Number(player.recording.startNs) / 1e9 } : undefined);
    this.inspector.show(this.inspect(), this.renderer.selected.size, this.camera.following !== undefined);
  }

  hook(): CockpitHook {
    return {
      follow: (id) => {
        if (id === null) return this.camera.follow(undefined);
        if (!this.renderer.drawing.store.get(id)) throw new Error(`follow: agentId: no agent '${id}'`);
        this.camera.follow(id);
      },
      following: () => this.camera.following,
      frame: (ids) => this.camera.frame(ids ?? [...this.renderer.selected]),
      topView: (on) => {
        if (on !== undefined) this.camera.setTop(on);
        return this.camera.top;
      },
      resetView: () => this.camera.reset(),
      cameraMoving: () => this.camera.moving(),
      inspect: (id) => this.inspect(id),
      cursor: () => this.cursorAt,
      measure: (a, b) => this.measureTool.set(a, b),
      hubTime: () => this.app.hubNow(),
      drawnCommand: () => this.path.count,
      help: (on) => {
        this.help.show(on);
        return this.help.visible();
      },
    };
  }
}
