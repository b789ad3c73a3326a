import * as THREE from 'three';
import { CameraPose } from './staticPose';

// The static layer: sky, terrain, city, ballpark and grid never change after they are built, only
// the camera moves them. Under software WebGL they are about half of a frame's rasterising, so while
// the camera is still they are drawn once into a render target (colour and depth), and every frame
// puts that picture back with a full-screen triangle that copies the colour and writes the depth
// (gl_FragDepth), or on request with one blitFramebuffer of colour and depth where the canvas's depth
// format allows it (checked once; the triangle otherwise: under SwiftShader the blit measured a little
// slower than the triangle, so the triangle is the default), then draws the dynamic objects (fleet, trails,
// overlays...) over it, depth tested
// against the city, without clearing. While the camera moves the scene is drawn directly as before:
// there the cache would only add a pass.
//
// Exactness: three.js draws into a render target in the linear working colour space, which would
// store, and blend the transparent grid, differently from the canvas (sRGB-encoded 8-bit values,
// blended as such). Marked as an XR target, three writes the target's own colour space instead: with
// colorSpace sRGB and an explicit RGBA8 format (no hardware encoding), the target holds exactly the
// bytes the canvas would, blended the same way, and the copy is bit for bit. The depth target is
// 24-bit depth with 8-bit stencil like the canvas's depth buffer (what a blit needs), so the depth
// written back is the depth the direct path has.

/** The three.js layer of static objects. The camera sees layer 0 (dynamic) and this one. */
export const STATIC_LAYER = 1;

/** Pixels of picture motion under which the camera counts as still (see staticPose.ts). */
export const STILL_PX = 0.25;
/** Frames the camera must have been still before the cache is used (a moving camera renders directly). */
export const STILL_FRAMES = 3;

/** How the last frame was drawn: directly; from the cache; from the cache, rebuilt first. */
export type StaticPath = 'direct' | 'cached' | 'rebuilt';

/** How the cache is put back: one blitFramebuffer, or the full-screen triangle. */
export type CopyMode = 'blit' | 'triangle';

/** Puts an object and everything under it in the static layer. */
export function markStatic(object: THREE.Object3D): void {
  object.traverse((o) => o.layers.set(STATIC_LAYER));
}

/** Lights light both passes. */
export function markBothLayers(object: THREE.Object3D): void {
  object.traverse((o) => {
    o.layers.enable(0);
    o.layers.enable(STATIC_LAYER);
  });
}

const COPY_VERTEX = /* glsl */ `
in vec3 position;
void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }
`;
const COPY_FRAGMENT = /* glsl */ `
precision highp float;
precision highp sampler2D;
uniform sampler2D colour;
uniform sampler2D depth;
out vec4 outColour;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  outColour = texelFetch(colour, p, 0);
  gl_FragDepth = texelFetch(depth, p, 0).r;
}
`;

export class StaticLayer {
  /** False: always draw directly (`?static=direct`, the benchmarks' baseline). */
  enabled = true;
  /** How the last frame was drawn. */
  path: StaticPath = 'direct';
  /** Times the cache was (re)drawn. */
  rebuilds = 0;
  /** Draw calls of the last frame, over all its passes. */
  drawCalls = 0;
  /** How the cache is put back; a 'blit' that fails turns into the triangle for good. */
  copyMode: CopyMode = 'triangle';
  private blitChecked = false;
  private stillFrames = 0;
  private dirty = true;
  private readonly previous = new CameraPose();
  private readonly cachedPose = new CameraPose();
  private target: THREE.WebGLRenderTarget | null = null;
  private readonly copyScene = new THREE.Scene();
  private readonly copyCamera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  private readonly copyMaterial: THREE.RawShaderMaterial;
  private readonly size = new THREE.Vector2();

  constructor(
    private readonly renderer: THREE.WebGLRenderer,
    private readonly scene: THREE.Scene,
    private readonly camera: THREE.Camera,
  ) {
    camera.layers.enable(STATIC_LAYER);
    this.copyMaterial = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: COPY_VERTEX,
      fragmentShader: COPY_FRAGMENT,
      uniforms: { colour: { value: null }, depth: { value: null } },
      // Writes every pixel's colour and depth whatever was there: depth testing must be on for the
      // depth to be written at all, so it always passes.
      depthTest: true,
      depthWrite: true,
      depthFunc: THREE.AlwaysDepth,
      blending: THREE.NoBlending,
      toneMapped: false,
    });
    const triangle = new THREE.BufferGeometry();
    triangle.setAttribute('position', new THREE.BufferAttribute(new Float32Array([-1, -1, 0, 3, -1, 0, -1, 3, 0]), 3));
    const copy = new THREE.Mesh(triangle, this.copyMaterial);
    copy.frustumCulled = false;
    this.copyScene.add(copy);
  }

  /** The static content changed: the next cached frame draws it again. */
  invalidate(): void {
    this.dirty = true;
  }

  /** Turns the cache on or off (off frees the target). */
  setEnabled(on: boolean): void {
    this.enabled = on;
    if (!on) this.dispose();
  }

  dispose(): void {
    this.target?.depthTexture?.dispose();
    this.target?.dispose();
    this.target = null;
    this.dirty = true;
  }

  /**
   * Draws the frame: directly while the camera moves (or the cache is off), else from the cache,
   * redrawn first when the pose, the buffer size or the static content changed. `force` is for
   * benchmarks: that path whatever the camera does ('rebuilt' redraws the cache every time).
   */
  draw(force?: StaticPath): StaticPath {
    const { renderer, camera } = this;
    camera.updateMatrixWorld();
    renderer.getDrawingBufferSize(this.size);
    const w = this.size.x;
    const h = this.size.y;
    const moved = this.previous.shiftTo(camera, w, h) > STILL_PX;
    this.stillFrames = moved ? 0 : this.stillFrames + 1;
    this.previous.capture(camera, w, h);

    const stale = this.dirty || this.target === null || this.cachedPose.shiftTo(camera, w, h) > STILL_PX;
    let path: StaticPath;
    if (force) path = force === 'cached' && stale ? 'rebuilt' : force;
    else if (!this.enabled || this.stillFrames < STILL_FRAMES) path = 'direct';
    else path = stale ? 'rebuilt' : 'cached';

    const autoReset = renderer.info.autoReset;
    renderer.info.autoReset = false;
    renderer.info.reset();
    try {
      if (path === 'direct') renderer.render(this.scene, camera);
      else {
        if (path === 'rebuilt') this.rebuild(w, h);
        this.composite();
      }
    } finally {
      renderer.info.autoReset = autoReset;
    }
    this.drawCalls = renderer.info.render.calls;
    this.path = path;
    return path;
  }

  private rebuild(w: number, h: number): void {
    const { renderer, camera } = this;
    if (!this.target || this.target.width !== w || this.target.height !== h) {
      this.dispose();
      this.target = this.createTarget(w, h);
    }
    const mask = camera.layers.mask;
    camera.layers.set(STATIC_LAYER);
    const before = renderer.getRenderTarget();
    try {
      renderer.setRenderTarget(this.target);
      renderer.render(this.scene, camera);
    } finally {
      renderer.setRenderTarget(before);
      camera.layers.mask = mask;
    }
    this.cachedPose.capture(camera, w, h);
    this.dirty = false;
    this.rebuilds++;
  }

  /** The cached colour and depth into the canvas, then the dynamic objects over them. */
  private composite(): void {
    const { renderer, scene, camera } = this;
    const target = this.target!;
    this.copyMaterial.uniforms.colour.value = target.texture;
    this.copyMaterial.uniforms.depth.value = target.depthTexture;
    const autoClear = renderer.autoClear;
    const background = scene.background;
    const mask = camera.layers.mask;
    renderer.autoClear = false;
    try {
      if (this.copyMode !== 'blit' || !this.blit(target)) renderer.render(this.copyScene, this.copyCamera);
      // A colour background clears even without autoClear: the cached picture already has it.
      scene.background = null;
      camera.layers.disable(STATIC_LAYER);
      renderer.render(scene, camera);
    } finally {
      scene.background = background;
      camera.layers.mask = mask;
      renderer.autoClear = autoClear;
    }
  }

  /**
   * Colour and depth of the cache into the canvas in one blit. It needs the canvas's depth format to
   * be the cache's (and a canvas without multisampling): checked on the first blit with getError
   * (which waits for the GPU process, so only once); false, and the triangle from then on, if not.
   */
  private blit(target: THREE.WebGLRenderTarget): boolean {
    const renderer = this.renderer;
    const gl = renderer.getContext() as WebGL2RenderingContext;
    if (typeof gl.blitFramebuffer !== 'function') {
      this.copyMode = 'triangle';
      return false;
    }
    const framebuffer = (renderer.properties.get(target) as { __webglFramebuffer?: WebGLFramebuffer }).__webglFramebuffer;
    if (!framebuffer) {
      this.copyMode = 'triangle';
      return false;
    }
    if (!this.blitChecked) while (gl.getError() !== gl.NO_ERROR); // earlier errors are not the blit's
    // Through three's state, which keeps its record of the bound framebuffers true.
    const state = renderer.state;
    state.bindFramebuffer(gl.READ_FRAMEBUFFER, framebuffer);
    state.bindFramebuffer(gl.DRAW_FRAMEBUFFER, null);
    gl.blitFramebuffer(0, 0, target.width, target.height, 0, 0, target.width, target.height, gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT, gl.NEAREST);
    state.bindFramebuffer(gl.READ_FRAMEBUFFER, null); // readPixels reads the canvas again
    if (!this.blitChecked) {
      this.blitChecked = true;
      if (gl.getError() !== gl.NO_ERROR) {
        this.copyMode = 'triangle';
        return false;
      }
    }
    return true;
  }

  private createTarget(w: number, h: number): THREE.WebGLRenderTarget {
    const depthTexture = new THREE.DepthTexture(w, h, THREE.UnsignedInt248Type, undefined, undefined, undefined, undefined, undefined, undefined, THREE.DepthStencilFormat);
    const target = new THREE.WebGLRenderTarget(w, h, {
      format: THREE.RGBAFormat,
      type: THREE.UnsignedByteType,
      colorSpace: THREE.SRGBColorSpace,
      minFilter: THREE.NearestFilter,
      magFilter: THREE.NearestFilter,
      generateMipmaps: false,
      depthBuffer: true,
      depthTexture,
      // An antialiased canvas (a GPU) gets an antialiased cache (resolved into the textures).
      samples: this.renderer.getContext().getContextAttributes()?.antialias ? 4 : 0,
    });
    target.texture.internalFormat = 'RGBA8';
    // See the header: three writes this target's colour space (sRGB), as it does for the canvas.
    (target as THREE.WebGLRenderTarget & { isXRRenderTarget: boolean }).isXRRenderTarget = true;
    return target;
  }
}
