import { describe, expect, it } from 'vitest';
import * as THREE from 'three';
import { markBothLayers, markStatic, STATIC_LAYER, STILL_FRAMES, STILL_PX, StaticLayer, type StaticPath } from '../src/scene/staticLayer';
import { CameraPose } from '../src/scene/staticPose';

// The static-layer cache without a GPU: when it draws directly, rebuilds or reuses the cache, and
// what each pass sees (layers, background, target). The pixels themselves are compared in the
// browser (e2e/static-layer.spec.ts).

interface Pass {
  target: 'canvas' | 'cache';
  scene: 'world' | 'copy';
  layers: number;
  background: boolean;
  autoClear: boolean;
}

/** Records every render call: the one-module fake of three's WebGLRenderer the layer talks to. */
class RecordingRenderer {
  passes: Pass[] = [];
  autoClear = true;
  info = { autoReset: true, render: { calls: 0 }, reset: () => (this.info.render.calls = 0) };
  width = 640;
  height = 400;
  private target: THREE.WebGLRenderTarget | null = null;
  properties = { get: () => ({}) };
  /** A context without blitFramebuffer: the cache is put back with the full-screen triangle. */
  getContext() {
    return { getContextAttributes: () => ({ antialias: false }) };
  }
  constructor(private readonly world: THREE.Scene) {}
  getDrawingBufferSize(v: THREE.Vector2): THREE.Vector2 {
    return v.set(this.width, this.height);
  }
  getRenderTarget(): THREE.WebGLRenderTarget | null {
    return this.target;
  }
  setRenderTarget(t: THREE.WebGLRenderTarget | null): void {
    this.target = t;
  }
  render(scene: THREE.Scene, camera: THREE.Camera): void {
    this.info.render.calls++;
    this.passes.push({ target: this.target ? 'cache' : 'canvas', scene: scene === this.world ? 'world' : 'copy', layers: camera.layers.mask, background: scene.background !== null, autoClear: this.autoClear });
  }
}

function setup() {
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xdfe9f2);
  const camera = new THREE.PerspectiveCamera(50, 1.6, 3, 40_000);
  camera.up.set(0, 0, 1);
  camera.position.set(-650, -1100, 620);
  camera.lookAt(0, 0, 40);
  const renderer = new RecordingRenderer(scene);
  const layer = new StaticLayer(renderer as unknown as THREE.WebGLRenderer, scene, camera);
  const frames = (n: number): StaticPath[] => Array.from({ length: n }, () => layer.draw());
  return { scene, camera, renderer, layer, frames };
}

const BOTH = (1 << 0) | (1 << STATIC_LAYER);

describe('static layer cache', () => {
  it('draws directly until the camera has been still for a few frames, then rebuilds once and reuses the cache', () => {
    const { frames, layer, renderer } = setup();
    expect(frames(STILL_FRAMES)).toEqual(Array(STILL_FRAMES).fill('direct'));
    expect(renderer.passes.every((p) => p.target === 'canvas' && p.scene === 'world' && p.layers === BOTH && p.background)).toBe(true);
    renderer.passes = [];
    expect(frames(4)).toEqual(['rebuilt', 'cached', 'cached', 'cached']);
    expect(layer.rebuilds).toBe(1);
    // The rebuild: the static layer alone into the cache, cleared with the background; every frame then
    // copies the cache to the canvas and draws the dynamic layer over it, without clearing.
    expect(renderer.passes.slice(0, 3)).toEqual([
      { target: 'cache', scene: 'world', layers: 1 << STATIC_LAYER, background: true, autoClear: true },
      { target: 'canvas', scene: 'copy', layers: 1 << 0, background: false, autoClear: false },
      { target: 'canvas', scene: 'world', layers: 1 << 0, background: false, autoClear: false },
    ]);
    expect(renderer.passes.slice(3)).toHaveLength(6);
    expect(renderer.passes.slice(3).every((p) => p.target === 'canvas' && !p.autoClear)).toBe(true);
    expect(layer.drawCalls).toBe(2);
    expect(layer.path).toBe('cached');
  });

  it('leaves the camera, the scene and the renderer as it found them', () => {
    const { frames, camera, scene, renderer } = setup();
    frames(STILL_FRAMES + 2);
    expect(camera.layers.mask).toBe(BOTH);
    expect(scene.background).not.toBeNull();
    expect(renderer.autoClear).toBe(true);
    expect(renderer.info.autoReset).toBe(true);
    expect(renderer.getRenderTarget()).toBeNull();
  });

  it('goes direct while the camera moves, and rebuilds once it is still again', () => {
    const { frames, camera } = setup();
    frames(STILL_FRAMES + 1);
    const paths: StaticPath[] = [];
    for (let i = 0; i < 5; i++) {
      camera.position.x += 5;
      camera.lookAt(0, 0, 40);
      paths.push(...frames(1));
    }
    expect(paths).toEqual(Array(5).fill('direct'));
    expect(frames(STILL_FRAMES + 1)).toEqual([...Array(STILL_FRAMES - 1).fill('direct'), 'rebuilt', 'cached']);
  });

  it('counts the creep of orbit damping (far below a pixel) as still, and rebuilds when it adds up', () => {
    const { frames, camera, layer } = setup();
    frames(STILL_FRAMES + 1);
    const rebuilds = layer.rebuilds;
    // 1e-4 m a frame, seen at 20 m, is 0.002 px here: 20 such frames stay on the cache.
    const paths: StaticPath[] = [];
    for (let i = 0; i < 20; i++) {
      camera.position.y += 1e-4;
      paths.push(...frames(1));
    }
    expect(paths.every((p) => p === 'cached')).toBe(true);
    expect(layer.rebuilds).toBe(rebuilds);
    // Steps of 0.04 px (still, frame to frame) redraw the cache once they add up past the threshold.
    for (let i = 0; i < 10; i++) {
      camera.position.y += 2e-3;
      paths.push(...frames(1));
    }
    expect(layer.rebuilds).toBeGreaterThan(rebuilds);
    expect(paths.at(-1)).toBe('cached');
  });

  it('rebuilds after a resize of the buffer, a new projection, or invalidate()', () => {
    const { frames, renderer, camera, layer } = setup();
    frames(STILL_FRAMES + 1);
    renderer.width = 800;
    expect(frames(STILL_FRAMES + 2).slice(-2)).toEqual(['rebuilt', 'cached']);
    camera.fov = 40;
    camera.updateProjectionMatrix();
    expect(frames(STILL_FRAMES + 2).slice(-2)).toEqual(['rebuilt', 'cached']);
    const n = layer.rebuilds;
    layer.invalidate();
    expect(frames(2)).toEqual(['rebuilt', 'cached']);
    expect(layer.rebuilds).toBe(n + 1);
  });

  it('puts the cache back with the triangle when a blit is asked for but the context has none', () => {
    const { frames, layer, renderer } = setup();
    layer.copyMode = 'blit';
    frames(STILL_FRAMES + 1);
    expect(layer.copyMode).toBe('triangle');
    expect(renderer.passes.at(-2)?.scene).toBe('copy');
  });

  it('is off with setEnabled(false) and forced paths still work', () => {
    const { frames, layer } = setup();
    layer.setEnabled(false);
    expect(frames(STILL_FRAMES + 3).every((p) => p === 'direct')).toBe(true);
    expect(layer.draw('cached')).toBe('rebuilt'); // nothing cached yet
    expect(layer.draw('cached')).toBe('cached');
    expect(layer.draw('rebuilt')).toBe('rebuilt');
    expect(layer.draw('direct')).toBe('direct');
    layer.setEnabled(true);
    expect(frames(1)).toEqual(['cached']); // the forced rebuild above is of this pose
  });
});

describe('camera pose shift', () => {
  const camera = new THREE.PerspectiveCamera(50, 1.6, 3, 40_000);
  camera.position.set(0, -1000, 500);
  camera.lookAt(0, 0, 0);
  camera.updateMatrixWorld();
  const pose = new CameraPose();

  it('is Infinity before a capture, for another size or projection; 0 for the same pose', () => {
    expect(pose.shiftTo(camera, 640, 400)).toBe(Infinity);
    pose.capture(camera, 640, 400);
    expect(pose.shiftTo(camera, 640, 400)).toBe(0);
    expect(pose.shiftTo(camera, 640, 401)).toBe(Infinity);
    const other = camera.clone();
    other.far = 30_000;
    other.updateProjectionMatrix();
    expect(pose.shiftTo(other, 640, 400)).toBe(Infinity);
  });

  it('measures a turn and a move in pixels of picture motion', () => {
    pose.capture(camera, 640, 400);
    const focal = 200 / Math.tan(THREE.MathUtils.degToRad(25));
    const turned = camera.clone();
    turned.rotateY(1e-3);
    turned.updateMatrixWorld();
    expect(pose.shiftTo(turned, 640, 400)).toBeCloseTo(focal * 1e-3, 1);
    const moved = camera.clone();
    moved.position.x += 0.01;
    moved.updateMatrixWorld();
    expect(pose.shiftTo(moved, 640, 400)).toBeCloseTo((focal * 0.01) / 20, 3);
    expect(STILL_PX).toBeLessThan(0.5);
  });
});

describe('marking layers', () => {
  it('puts a group and its children in the static layer only, lights in both', () => {
    const group = new THREE.Group();
    const child = new THREE.Mesh();
    group.add(new THREE.Group().add(child));
    markStatic(group);
    expect(child.layers.mask).toBe(1 << STATIC_LAYER);
    const light = new THREE.DirectionalLight();
    markBothLayers(light);
    expect(light.layers.mask).toBe(BOTH);
  });
});
