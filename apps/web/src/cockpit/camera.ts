import * as THREE from 'three';
import type { Renderer } from '../render';

// The cockpit's camera moves: follow one agent by id (the id survives a hand-over, so the camera
// keeps following when the owner changes), frame a set of agents, a top-down map view, reset.
// Every move is a glide: each frame the orbit target and the camera's offset from it approach
// their goals exponentially (time constant TAU_S), whatever the frame rate, so nothing jumps.

const TAU_S = 0.25;
/** The view `npm start` opens with (see scene/view.ts). */
export const HOME = { position: new THREE.Vector3(-650, -1100, 620), target: new THREE.Vector3(0, 0, 40) };
/** Top view: straight down from this height above the target, a hair south so the orbit keeps its up axis. */
const TOP_MIN_HEIGHT = 400;

export class CameraRig {
  /** The agent followed, by id; undefined: free camera. */
  following: string | undefined;
  /** True while the top-down map view is on. */
  top = false;
  private goalTarget: THREE.Vector3 | undefined;
  private goalOffset: THREE.Vector3 | undefined;
  /** The offset before the top view, restored when it is switched off. */
  private sideOffset: THREE.Vector3 | undefined;
  private last = 0;
  private readonly at = new THREE.Vector3();
  private readonly listeners = new Set<() => void>();

  constructor(private readonly renderer: Renderer) {}

  onChange(l: () => void): void {
    this.listeners.add(l);
  }

  private changed(): void {
    for (const l of this.listeners) l();
  }

  /** Where an agent is drawn now (ENU), or undefined when it is not drawn. */
  drawnPosition(id: string): THREE.Vector3 | undefined {
    const at: [number, number, number] = [0, 0, 0];
    if (this.renderer.fleet.positionOf(id, at)) return new THREE.Vector3(...at);
    const r = this.renderer.drawing.store.get(id);
    return r ? new THREE.Vector3(...r.state.position) : undefined;
  }

  follow(id: string | undefined): void {
    this.following = id;
    this.changed();
  }

  /** Frames the agents (all drawn ones when `ids` is empty): centre on them, distance to fit them in view. */
  frame(ids: readonly string[]): boolean {
    const points: THREE.Vector3[] = [];
    if (ids.length === 0) this.renderer.fleet.forEachDrawn((_r, x, y, z) => void points.push(new THREE.Vector3(x, y, z)));
    const at: [number, number, number] = [0, 0, 0];
    for (const id of new Set(ids)) if (this.renderer.fleet.positionOf(id, at)) points.push(new THREE.Vector3(...at));
    if (points.length === 0) return false;
    const box = new THREE.Box3().setFromPoints(points);
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const { camera, controls } = this.renderer.stage;
    const fov = THREE.MathUtils.degToRad(camera.fov) / 2;
    const fit = Math.min(fov, Math.atan(Math.tan(fov) * camera.aspect));
    const distance = Math.max(120, (sphere.radius * 1.4) / Math.sin(fit));
    const dir = camera.position.clone().sub(controls.target).normalize();
    this.goalTarget = sphere.center.clone();
    this.goalOffset = dir.multiplyScalar(distance);
    return true;
  }

  /** The top-down map view on or off (undefined: toggle); off glides back to the angle it had. */
  setTop(on = !this.top): void {
    const { camera, controls } = this.renderer.stage;
    const offset = camera.position.clone().sub(controls.target);
    if (on && !this.top) {
      this.sideOffset = offset.clone();
      const height = Math.max(TOP_MIN_HEIGHT, offset.length());
      this.goalOffset = new THREE.Vector3(0, -height * 1e-3, height);
    } else if (!on && this.top) {
      const back = this.sideOffset ?? HOME.position.clone().sub(HOME.target);
      this.goalOffset = back.clone().setLength(Math.max(offset.length(), 200));
    }
    this.top = on;
    this.changed();
  }

  /** Back to the opening view; stops following and leaves the top view. */
  reset(): void {
    this.following = undefined;
    this.top = false;
    this.goalTarget = HOME.target.clone();
    this.goalOffset = HOME.position.clone().sub(HOME.target);
    this.changed();
  }

  /** True while a glide is under way (tests wait for it to settle). */
  moving(): boolean {
    return this.goalTarget !== undefined || this.goalOffset !== undefined;
  }

  /** Called before the orbit controls update, once per drawn frame. */
  update(nowMs: number): void {
    const dt = this.last === 0 ? 1 / 60 : Math.min(1, (nowMs - this.last) / 1000);
    this.last = nowMs;
    const { camera, controls } = this.renderer.stage;
    if (this.following) {
      const p = this.drawnPosition(this.following);
      if (p) this.goalTarget = p;
    }
    if (!this.goalTarget && !this.goalOffset) return;
    const k = 1 - Math.exp(-dt / TAU_S);
    const offset = this.at.copy(camera.position).sub(controls.target);
    if (this.goalOffset) {
      offset.lerp(this.goalOffset, k);
      if (offset.distanceTo(this.goalOffset) < 0.5) {
        offset.copy(this.goalOffset);
        this.goalOffset = undefined;
      }
    }
    if (this.goalTarget) {
      controls.target.lerp(this.goalTarget, k);
      if (controls.target.distanceTo(this.goalTarget) < 0.2) {
        controls.target.copy(this.goalTarget);
        if (!this.following) this.goalTarget = undefined;
      }
      if (this.following) this.goalTarget = undefined; // set again from the agent next frame
    }
    camera.position.copy(controls.target).add(offset);
    // Clamp to the map view only once the glide has arrived there (a clamp mid-glide would jump).
    controls.maxPolarAngle = this.top && !this.goalOffset ? 0.02 : Math.PI * 0.49;
  }
}
