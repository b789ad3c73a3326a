import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { buildBallpark } from './ballpark';
import { buildCity, buildTerrain } from './city';
import { markBothLayers, markStatic } from './staticLayer';
import { ViewSize, type ViewSizeLike } from './viewSize';

// The static stage: renderer, a z-up camera (the scene is in ENU metres: x east, y north, z up),
// orbit/pan/zoom controls, sky, light, a 100 m grid and the waterfront.

export interface Stage {
  renderer: THREE.WebGLRenderer;
  scene: THREE.Scene;
  camera: THREE.PerspectiveCamera;
  controls: OrbitControls;
  grid: THREE.GridHelper;
  /** The canvas's CSS size as of the last resize: what the render loop reads, instead of the layout. */
  size: ViewSizeLike;
  resize(): void;
}

function sky(): THREE.Mesh {
  const geometry = new THREE.SphereGeometry(25_000, 32, 16);
  const position = geometry.getAttribute('position');
  const colors = new Float32Array(position.count * 3);
  const zenith = new THREE.Color(0x3f7fc9);
  const horizon = new THREE.Color(0xdfe9f2);
  const c = new THREE.Color();
  for (let i = 0; i < position.count; i++) {
    // SphereGeometry's poles are on y; after the rotation below, y becomes up (z).
    const up = Math.max(0, position.getY(i) / 25_000);
    c.copy(horizon).lerp(zenith, Math.pow(up, 0.6));
    c.toArray(colors, i * 3);
  }
  geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
  geometry.rotateX(Math.PI / 2);
  const mesh = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.BackSide, fog: false, depthWrite: false }));
  mesh.name = 'sky';
  mesh.renderOrder = -1;
  return mesh;
}

/** True when WebGL runs on a CPU rasteriser (SwiftShader, llvmpipe): then every pixel counts. */
export function softwareRendering(): boolean {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return true;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(name);
}

export interface StageOptions {
  /** Render resolution relative to CSS pixels; default 0.5 on a CPU rasteriser (fill rate is what it lacks), else the device's (max 2). */
  pixelRatio?: number;
}

export function createStage(canvas: HTMLCanvasElement, options: StageOptions = {}): Stage {
  const software = softwareRendering();
  // preserveDrawingBuffer lets tests and screenshots read back the last frame.
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: !software, preserveDrawingBuffer: true, powerPreference: 'high-performance' });
  renderer.setPixelRatio(options.pixelRatio ?? (software ? 0.5 : Math.min(window.devicePixelRatio, 2)));
  renderer.info.autoReset = true;

  const scene = new THREE.Scene();
  scene.matrixWorldAutoUpdate = false; // the renderer's update does it once per frame, timed
  scene.background = new THREE.Color(0xdfe9f2);
  scene.fog = new THREE.Fog(0xdfe9f2, 4_000, 16_000);

  const camera = new THREE.PerspectiveCamera(50, 1, 3, 40_000);
  camera.up.set(0, 0, 1);
  camera.position.set(-650, -1100, 620);

  const controls = new OrbitControls(camera, canvas);
  controls.target.set(0, 0, 40);
  controls.enableDamping = true;
  controls.dampingFactor = 0.12;
  controls.screenSpacePanning = false; // pan along the ground
  controls.maxPolarAngle = Math.PI * 0.49;
  controls.minDistance = 20;
  controls.maxDistance = 12_000;
  controls.update();

  const hemi = new THREE.HemisphereLight(0xeaf2ff, 0x6b6355, 1.6);
  hemi.position.set(0, 0, 1);
  const sun = new THREE.DirectionalLight(0xfff1dc, 2.2);
  sun.position.set(-1200, -800, 2000);
  scene.add(sky(), hemi, sun);

  scene.add(buildTerrain(), buildBallpark(), buildCity());

  // 100 m grid, 4 km across, lying on the ground (GridHelper is built in the xz plane).
  const grid = new THREE.GridHelper(4_000, 40, 0x2f3b47, 0x46525e);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = 1.2;
  const gm = grid.material as THREE.Material;
  gm.transparent = true;
  gm.opacity = 0.45;
  gm.depthWrite = false;
  grid.name = 'grid-100m';
  scene.add(grid);

  // Everything above but the lights is the static layer (drawn once per camera pose: staticLayer.ts);
  // the lights light both it and the dynamic objects added later.
  for (const object of scene.children) {
    if (object instanceof THREE.Light) markBothLayers(object);
    else markStatic(object);
  }

  const size = new ViewSize(canvas);
  const apply = () => {
    renderer.setSize(size.width, size.height, false);
    camera.aspect = size.width / size.height;
    camera.updateProjectionMatrix();
  };
  const resize = () => {
    size.measure();
    apply();
  };
  apply();
  window.addEventListener('resize', resize);
  // A change of the canvas's box without a window resize (CSS, a zoom) reaches the cache here.
  size.observe(() => size.measure() && apply());
  return { renderer, scene, camera, controls, grid, size, resize };
}

/** Pixels that 100 m span at the orbit target: drives the DOM scale bar. */
export function pixelsPer100m(camera: THREE.PerspectiveCamera, target: THREE.Vector3, viewportHeight: number): number {
  const dist = camera.position.distanceTo(target);
  const visible = 2 * dist * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2);
  return (100 / visible) * viewportHeight;
}
