import { expect, test, type Page } from '@playwright/test';
import { BRIDGE } from '../apps/web/src/scene/geography';
import { openTab, POLL } from './helpers';

// The static-layer cache: with a still camera the tab draws the sky, terrain, city, ballpark and
// grid once into a render target and puts them back every frame before drawing the agents. Here the
// cached picture is compared with the directly drawn one (same camera, same agents: nearly the same
// pixels), an agent in front of one of the Bay Bridge's towers must be drawn and one behind it must
// be hidden (the cached depth is right), and after a camera move, a drag (with the orbit's damping
// after it) and a resize the frames are drawn directly until the camera is still, then the cache is
// drawn again (the picture changes and matches the direct one again). Pixels are read back from the WebGL canvas
// (preserveDrawingBuffer) in the page and compared there.

type Path = 'direct' | 'cached' | 'rebuilt';

// The bridge's first tower (scene/city.ts: 8 m along the span, 26 m across, 160 m tall, at 12 %).
const [x0, y0] = BRIDGE.from;
const [x1, y1] = BRIDGE.to;
const span = Math.hypot(x1 - x0, y1 - y0);
const along: [number, number] = [(x1 - x0) / span, (y1 - y0) / span];
const tower: [number, number] = [x0 + (x1 - x0) * 0.12, y0 + (y1 - y0) * 0.12];
const onAxis = (metres: number, up: number): [number, number, number] => [tower[0] + along[0] * metres, tower[1] + along[1] * metres, up];

/**
 * Waits for the next frame drawn by `path` (after at least `after` frames from now), then keeps the
 * canvas's pixels in the page under `name`; returns that frame's cache status.
 */
type Status = ReturnType<Window['__cam']['staticCache']>;

async function capture(page: Page, name: string, path: Path | 'cache', after = 1): Promise<Status> {
  return page.evaluate(
    ([key, want, skip]) =>
      new Promise<Status>((resolve, reject) => {
        const start = window.__cam.staticCache().frames;
        const deadline = performance.now() + 30_000;
        const check = () => {
          const s = window.__cam.staticCache();
          const ok = want === 'cache' ? s.path !== 'direct' : s.path === want;
          if (s.frames >= start + skip && ok) {
            const gl = document.getElementById('view') as HTMLCanvasElement;
            const c = document.createElement('canvas');
            c.width = gl.width;
            c.height = gl.height;
            const ctx = c.getContext('2d')!;
            ctx.drawImage(gl, 0, 0);
            const shots = ((window as unknown as { __shots?: Record<string, ImageData> }).__shots ??= {});
            shots[key] = ctx.getImageData(0, 0, c.width, c.height);
            resolve(s);
          } else if (performance.now() > deadline) reject(new Error(`no frame drawn as '${want}' within 30 s (last: ${s.path})`));
          else requestAnimationFrame(check);
        };
        requestAnimationFrame(check);
      }),
    [name, path, after] as const,
  );
}

interface Diff {
  /** Pixels compared, and those whose largest channel difference exceeds the threshold. */
  pixels: number;
  differing: number;
  /** Largest channel difference, and the mean over all channels. */
  max: number;
  mean: number;
}

/** Compares two kept captures, the whole canvas or the square of `half` CSS pixels around a point. */
async function diff(page: Page, a: string, b: string, around?: [number, number], half = 0, threshold = 24): Promise<Diff> {
  return page.evaluate(
    ([ka, kb, at, h, t]) => {
      const shots = (window as unknown as { __shots: Record<string, ImageData> }).__shots;
      const [A, B] = [shots[ka], shots[kb]];
      const canvas = document.getElementById('view') as HTMLCanvasElement;
      const scale = canvas.width / canvas.clientWidth;
      let [xa, xb, ya, yb] = [0, A.width, 0, A.height];
      if (at) {
        xa = Math.max(0, Math.floor((at[0] - h) * scale));
        xb = Math.min(A.width, Math.ceil((at[0] + h) * scale));
        ya = Math.max(0, Math.floor((at[1] - h) * scale));
        yb = Math.min(A.height, Math.ceil((at[1] + h) * scale));
      }
      let pixels = 0;
      let differing = 0;
      let max = 0;
      let sum = 0;
      for (let y = ya; y < yb; y++) {
        for (let x = xa; x < xb; x++) {
          const i = (y * A.width + x) * 4;
          let m = 0;
          for (let k = 0; k < 3; k++) {
            const d = Math.abs(A.data[i + k] - B.data[i + k]);
            sum += d;
            m = Math.max(m, d);
          }
          max = Math.max(max, m);
          pixels++;
          if (m > t) differing++;
        }
      }
      return { pixels, differing, max, mean: sum / (3 * Math.max(1, pixels)) };
    },
    [a, b, around ?? null, half, threshold] as const,
  );
}

/**
 * The path of every frame drawn from now on, until a frame came from the cache and at least
 * `frames` were drawn (or `ms` passed): start it before the camera moves.
 */
function tracePaths(page: Page, frames: number, ms: number): Promise<Path[]> {
  return page.evaluate(
    ([frames, ms]) =>
      new Promise<Path[]>((resolve) => {
        const paths: Path[] = [];
        let seen = window.__cam.staticCache().frames;
        const deadline = performance.now() + ms;
        const step = () => {
          const s = window.__cam.staticCache();
          if (s.frames !== seen) {
            seen = s.frames;
            paths.push(s.path);
          }
          if ((paths.includes('cached') && paths.length >= frames) || performance.now() > deadline) resolve(paths);
          else requestAnimationFrame(step);
        };
        requestAnimationFrame(step);
      }),
    [frames, ms] as const,
  );
}

/** Nearly the same picture: at most 0.2 % of the pixels visibly different, a tiny mean difference. */
function expectSame(d: Diff, what: string): void {
  expect(d.differing / d.pixels, `${what}: share of differing pixels (${JSON.stringify(d)})`).toBeLessThan(0.002);
  expect(d.mean, `${what}: mean channel difference`).toBeLessThan(0.5);
}

// Put back with the full-screen triangle (the default) or with a blit (?static=blit, which headless
// Chromium's canvas allows): both are checked.
for (const copy of ['triangle', 'blit'] as const) {
  test(`the cached static layer (put back with ${copy === 'blit' ? 'a blit' : 'the triangle'}) draws what the direct path draws, hides what is behind the city, and follows the camera`, async ({ browser }, testInfo) => {
    const { page, context } = await openTab(browser, copy === 'blit' ? '?maxFps=10&static=blit' : '?maxFps=10');
    const status = await page.evaluate(() => window.__cam.staticCache());
    expect(status.on, 'the cache is on by default').toBe(true);
    expect(status.copy).toBe(copy);

    // Look along the bridge at its first tower from 150 m, 110 m up; nothing else drawn yet.
    await page.evaluate(([eye, at]) => window.__cam.view(eye, at), [onAxis(-150, 110), onAxis(0, 110)] as const);
    const first = await capture(page, 'static-cached', 'cached');
    expect(first.rebuilds).toBeGreaterThanOrEqual(1);
    await page.evaluate(() => window.__cam.staticCache(false));
    await capture(page, 'static-direct', 'direct');
    expectSame(await diff(page, 'static-cached', 'static-direct'), 'the static stage, cached against direct');

    // An air taxi 60 m in front of the tower, one 40 m behind it, on the line of sight, hovering.
    await page.evaluate(() => window.__cam.staticCache(true));
    const front = await page.evaluate((p) => window.__cam.spawn({ type: 'vtol', position: p, name: 'in front' }), onAxis(-60, 110));
    const behind = await page.evaluate((p) => window.__cam.spawn({ type: 'vtol', position: p, name: 'behind' }), onAxis(40, 110));
    await page.waitForFunction(() => window.__cam.stats().agentsLive === 2, undefined, { ...POLL, timeout: 20_000 });
    const atFront = (await page.evaluate((id) => window.__cam.screenPosition(id), front))!;
    const atBehind = (await page.evaluate((id) => window.__cam.screenPosition(id), behind))!;
    expect(atFront, 'the front agent projects on screen').toBeDefined();
    expect(atBehind, 'the agent behind projects on screen').toBeDefined();

    await capture(page, 'agents-cached', 'cached', 3);
    await page.evaluate(() => window.__cam.staticCache(false));
    await capture(page, 'agents-direct', 'direct');
    await page.evaluate(() => window.__cam.staticCache(true));
    expectSame(await diff(page, 'agents-cached', 'agents-direct'), 'agents over the cached stage against direct');

    // The agent in front is drawn over the tower, the one behind is hidden by it, in both paths.
    for (const shot of ['agents-cached', 'agents-direct']) {
      const near = await diff(page, shot, 'static-cached', atFront, 5);
      expect(near.differing, `${shot}: the agent in front of the tower is drawn (${JSON.stringify(near)})`).toBeGreaterThan(10);
      const far = await diff(page, shot, 'static-cached', atBehind, 5);
      expect(far.differing, `${shot}: the agent behind the tower is hidden (${JSON.stringify(far)})`).toBe(0);
    }
    // timeParts hides parts of the scene while it draws and shows them again: the air taxi in front is drawn after it.
    const parts = await page.evaluate(() => window.__cam.timeParts(2));
    for (const [form, ms] of Object.entries(parts)) expect(ms, `timeParts: ${form}`).toBeGreaterThan(0);
    await capture(page, 'parts-after', 'cached', 2);
    expectSame(await diff(page, 'agents-cached', 'parts-after'), 'after timeParts against before');
    expect((await diff(page, 'parts-after', 'static-cached', atFront, 5)).differing, 'after timeParts the agent in front is drawn').toBeGreaterThan(10);
    const shot = testInfo.outputPath(`static-layer-cached-${copy}.png`);
    await page.locator('#view').screenshot({ path: shot });
    await testInfo.attach('cached', { path: shot, contentType: 'image/png' });

    // A camera move: drawn directly while the pose changes, then the cache is drawn again and used.
    const before = await page.evaluate(() => window.__cam.staticCache());
    const trace = tracePaths(page, 2, 30_000);
    // To the overview of the ballpark: city, grid over the land, fog in the distance.
    await page.evaluate(() => window.__cam.view([-420, -760, 420], [0, -100, 60]));
    const paths = await trace;
    expect(paths[0], `the first frame after the move is drawn directly (${paths.join(' ')})`).toBe('direct');
    expect(paths.indexOf('rebuilt'), `the cache is redrawn once still (${paths.join(' ')})`).toBeGreaterThan(0);
    expect(paths.at(-1)).toBe('cached');
    const moved = await capture(page, 'moved-cached', 'cached');
    expect(moved.rebuilds).toBeGreaterThan(before.rebuilds);
    const change = await diff(page, 'moved-cached', 'agents-cached');
    expect(change.differing / change.pixels, 'the picture changed with the camera').toBeGreaterThan(0.05);
    await page.evaluate(() => window.__cam.staticCache(false));
    await capture(page, 'moved-direct', 'direct');
    expectSame(await diff(page, 'moved-cached', 'moved-direct'), 'after the move, cached against direct');

    // A user's drag: the orbit's damping moves the camera for a while after the release; the frames
    // are drawn directly meanwhile, then from the cache drawn again, which matches the direct picture.
    await page.evaluate(() => window.__cam.staticCache(true));
    await capture(page, 'before-drag', 'cached');
    const box = (await page.locator('#view').boundingBox())!;
    await page.mouse.move(box.x + box.width * 0.3, box.y + box.height * 0.5);
    await page.mouse.down();
    for (let i = 1; i <= 5; i++) await page.mouse.move(box.x + box.width * (0.3 + 0.04 * i), box.y + box.height * 0.5);
    await page.mouse.up();
    const dragged = tracePaths(page, 1, 45_000);
    const dragPaths = await dragged;
    expect(dragPaths.slice(0, 3), `drawn directly while the camera glides on (${dragPaths.join(' ')})`).toEqual(['direct', 'direct', 'direct']);
    expect(dragPaths.at(-1), `cached again once still (${dragPaths.length} frames)`).toBe('cached');
    await capture(page, 'dragged-cached', 'cached');
    await page.evaluate(() => window.__cam.staticCache(false));
    await capture(page, 'dragged-direct', 'direct');
    expectSame(await diff(page, 'dragged-cached', 'dragged-direct'), 'after a drag, cached against direct');

    // A resize: a new drawing-buffer size, a new cache of that size.
    await page.evaluate(() => window.__cam.staticCache(true));
    const sized = await page.evaluate(() => window.__cam.staticCache().rebuilds);
    await page.setViewportSize({ width: 900, height: 640 });
    const resized = await capture(page, 'resized-cached', 'cached', 2);
    expect(resized.rebuilds).toBeGreaterThan(sized);
    expect(await page.evaluate(() => (document.getElementById('view') as HTMLCanvasElement).width)).toBe(await page.evaluate(() => (window as unknown as { __shots: Record<string, ImageData> }).__shots['resized-cached'].width));
    await page.evaluate(() => window.__cam.staticCache(false));
    await capture(page, 'resized-direct', 'direct');
    expectSame(await diff(page, 'resized-cached', 'resized-direct'), 'after a resize, cached against direct');

    expect((await page.evaluate(() => window.__cam.staticCache())).copy, 'the copy mode held').toBe(copy);
    expect(await page.evaluate(() => window.__cam.timeDraw(2, 'cached').length)).toBe(2);
    await expect(page.evaluate(() => window.__cam.timeParts(0))).rejects.toThrow('timeParts: rounds: must be a whole number from 1 to 200, got 0');
    await expect(page.evaluate(() => window.__cam.staticCache('yes' as unknown as boolean))).rejects.toThrow("staticCache: on: must be true or false, got yes");
    await context.close();
  });
}
